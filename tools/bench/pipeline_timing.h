// Timing a launch line to its end: frames counted where they leave one element, over the wall
// time from PLAYING to EOS, and the same from the first frame on (start-up left out: models
// loaded, shaders compiled). Repeated, the median run is the figure (this machine is noisy).
#pragma once

#include <gst/gst.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

// This process's resident memory in KiB (-1 where /proc cannot say).
inline long residentKiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

struct PipelineTiming {
  guint64 frames = 0;
  double seconds = 0;       // PLAYING to EOS
  double firstFrame = -1;   // PLAYING to the first frame out
  // Resident memory (KiB) sampled at every `sampleEvery`th frame out, when asked for.
  guint64 sampleEvery = 0;
  long rssFirst = -1, rssLast = -1, rssMax = -1;
  std::string error;
  double fps() const { return seconds > 0 ? frames / seconds : 0; }
  // From the first frame out to EOS: the pipeline's pace once running.
  double steadyFps() const { return seconds > firstFrame && frames > 1 ? (frames - 1) / (seconds - firstFrame) : 0; }
};

// Runs `launch`; frames are the buffers leaving the element named `counted`'s src pad. With
// `sampleEvery` > 0, the resident memory is read at every such frame.
inline PipelineTiming timePipeline(const std::string& launch, const char* counted = "probe", guint64 sampleEvery = 0) {
  using Clock = std::chrono::steady_clock;
  PipelineTiming r;
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(launch.c_str(), &err);
  if (!p || err) {
    r.error = err ? err->message : "parse failed";
    g_clear_error(&err);
    if (p) gst_object_unref(p);
    return r;
  }
  r.sampleEvery = sampleEvery;
  struct Count {
    PipelineTiming* r;
    Clock::time_point start;
  } count{&r, Clock::now()};
  GstElement* element = gst_bin_get_by_name(GST_BIN(p), counted);
  if (!element) {
    r.error = std::string("no element named ") + counted;
    gst_object_unref(p);
    return r;
  }
  GstPad* pad = gst_element_get_static_pad(element, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER,
                    [](GstPad*, GstPadProbeInfo*, gpointer data) {
                      auto* c = static_cast<Count*>(data);
                      if (c->r->frames++ == 0)
                        c->r->firstFrame = std::chrono::duration<double>(Clock::now() - c->start).count();
                      if (c->r->sampleEvery && c->r->frames % c->r->sampleEvery == 0) {
                        const long kib = residentKiB();
                        if (c->r->rssFirst < 0) c->r->rssFirst = kib;
                        c->r->rssLast = kib;
                        c->r->rssMax = std::max(c->r->rssMax, kib);
                      }
                      return GST_PAD_PROBE_OK;
                    },
                    &count, nullptr);
  gst_object_unref(pad);
  gst_object_unref(element);
  count.start = Clock::now();
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, GST_CLOCK_TIME_NONE,
                                             static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  r.seconds = std::chrono::duration<double>(Clock::now() - count.start).count();
  if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    r.error = e ? e->message : "error";
    g_clear_error(&e);
  }
  gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return r;
}

// The run of median frames/s (an empty timing where there is none).
inline PipelineTiming medianRun(std::vector<PipelineTiming> runs) {
  if (runs.empty()) return {};
  std::sort(runs.begin(), runs.end(), [](const PipelineTiming& a, const PipelineTiming& b) { return a.fps() < b.fps(); });
  return runs[runs.size() / 2];
}

// The run of median frames/s out of `times` runs (an error ends the runs and is returned).
inline PipelineTiming medianPipeline(const std::string& launch, int times = 3, const char* counted = "probe") {
  std::vector<PipelineTiming> runs;
  for (int i = 0; i < times; ++i) {
    runs.push_back(timePipeline(launch, counted));
    if (!runs.back().error.empty()) return runs.back();
  }
  return medianRun(runs);
}

// Two launch lines run in turn, `pairs` times: this machine's pace moves by a quarter or more
// over minutes, so a ratio of the two is taken from runs next to each other.
struct PairedTimings {
  std::vector<PipelineTiming> a, b;
  std::string error;  // the first run's error, if any
  // The median run of each by frames/s.
  PipelineTiming medianA() const { return medianRun(a); }
  PipelineTiming medianB() const { return medianRun(b); }
  // b's frames/s over a's, pair by pair, sorted; `steady`: after the first frame.
  std::vector<double> ratios(bool steady = false) const {
    std::vector<double> r;
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
      const double fa = steady ? a[i].steadyFps() : a[i].fps(), fb = steady ? b[i].steadyFps() : b[i].fps();
      if (fa > 0) r.push_back(fb / fa);
    }
    std::sort(r.begin(), r.end());
    return r;
  }

};

inline PairedTimings pairedPipelines(const std::string& a, const std::string& b, int pairs = 5) {
  PairedTimings t;
  for (int i = 0; i < pairs && t.error.empty(); ++i) {
    t.a.push_back(timePipeline(a));
    t.b.push_back(timePipeline(b));
    for (const PipelineTiming* r : {&t.a.back(), &t.b.back()})
      if (!r->error.empty() && t.error.empty()) t.error = r->error;
  }
  return t;
}

// "0.85 (0.80-0.91 over 5 pairs)": the median of sorted ratios and their range.
inline std::string ratioText(const std::vector<double>& sorted) {
  if (sorted.empty()) return "-";
  char text[96];
  std::snprintf(text, sizeof text, "%.2f (%.2f-%.2f over %zu pairs)", sorted[sorted.size() / 2], sorted.front(), sorted.back(),
                sorted.size());
  return text;
}

// The resident memory line of a run with samples: where it was at the first sample, at the end, at most.
inline void reportMemory(const PipelineTiming& t) {
  if (!t.error.empty() || t.rssFirst < 0) return;
  std::printf("  resident memory: %.1f MiB after %llu frames, %.1f MiB at the end, %.1f MiB at most\n", t.rssFirst / 1024.0,
              static_cast<unsigned long long>(t.sampleEvery), t.rssLast / 1024.0, t.rssMax / 1024.0);
}

// Before gst_init: the elements from another build's plugins/ folder only (a registry of its own,
// removed when the benchmark ends), for figures before and after a change in one run.
inline void useElementsFrom(const std::string& pluginDir) {
  static std::string registry;
  registry = std::string(g_get_tmp_dir()) + "/at_bench_registry_" + std::to_string(getpid()) + ".bin";
  g_setenv("GST_PLUGIN_PATH_1_0", pluginDir.c_str(), TRUE);
  g_setenv("GST_REGISTRY_1_0", registry.c_str(), TRUE);
  std::atexit([] { std::remove(registry.c_str()); });
}

// One figure line: frames/s over wall time, and after the first frame.
inline void reportTiming(const char* what, const PipelineTiming& t) {
  if (!t.error.empty()) {
    std::printf("  %s: error: %s\n", what, t.error.c_str());
    return;
  }
  std::printf("  %-58s %6.1f frames/s (%llu frames in %.1f s; %.1f frames/s after the first frame at %.1f s)\n", what,
              t.fps(), static_cast<unsigned long long>(t.frames), t.seconds, t.steadyFps(), t.firstFrame);
}
