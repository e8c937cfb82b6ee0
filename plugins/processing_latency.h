// The time an element spends on a frame, reported in the LATENCY query so that a live pipeline's
// sinks wait for frames that take that long instead of dropping them as late. Elements without
// look-ahead still add their processing time: BlazePose takes tens of milliseconds a frame on a
// CPU, the renderer several. The figure is measured, not guessed: the second-longest of the last
// 32 frames (one slow frame, a detection, does not raise it), with a quarter more as margin,
// rounded up to 5 ms. When it moves by more than that margin the element posts a LATENCY message
// and the pipeline redistributes the latency.
#pragma once

#include <gst/gst.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <mutex>

class ProcessingLatency {
 public:
  // A frame took `ns` of the element's own work; true when the element should post a LATENCY
  // message (gst_message_new_latency) because the figure to report has changed.
  bool record(GstClockTime ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    times_[next_ % times_.size()] = ns;
    next_++;
    const size_t n = std::min<size_t>(next_, times_.size());
    std::array<GstClockTime, 32> sorted = times_;
    std::sort(sorted.begin(), sorted.begin() + n, std::greater<GstClockTime>());
    const GstClockTime typical = n >= 2 ? sorted[1] : sorted[0];
    const GstClockTime step = 5 * GST_MSECOND;
    const GstClockTime estimate = (typical + typical / 4 + step - 1) / step * step;
    const GstClockTime now = reported_.load();
    const bool rise = estimate > now + std::max(step, now / 4);
    const bool fall = n == times_.size() && estimate < now / 2;
    if (!rise && !fall) return false;
    reported_.store(estimate);
    return true;
  }
  GstClockTime reported() const { return reported_.load(); }
  void reset() {
    std::lock_guard<std::mutex> lock(mutex_);
    next_ = 0;
    reported_.store(0);
  }
  // Answers a LATENCY query on `srcpad`: upstream's latency (asked through the default handler)
  // plus this element's, plus `held` (frames an element keeps back on purpose, a look-ahead).
  gboolean answer(GstPad* srcpad, GstObject* parent, GstQuery* query, GstClockTime held = 0) const {
    if (!gst_pad_query_default(srcpad, parent, query)) return FALSE;
    gboolean live = FALSE;
    GstClockTime min = 0, max = GST_CLOCK_TIME_NONE;
    gst_query_parse_latency(query, &live, &min, &max);
    const GstClockTime own = reported() + held;
    gst_query_set_latency(query, live, min + own, GST_CLOCK_TIME_IS_VALID(max) ? max + own : max);
    return TRUE;
  }

 private:
  std::mutex mutex_;
  std::array<GstClockTime, 32> times_{};
  size_t next_ = 0;
  std::atomic<GstClockTime> reported_{0};
};
