// Benchmark of the motion chain: frames/s of motionparse ! skelretarget (GStreamer, and the
// library alone), and foot skate (planted-foot drift per contact) with and without the foot lock.
// Usage: retarget_bench [DATA_DIR]   (default $ACTIONTRANSFER_DATA or ../shared/data)
#include "bench_main.h"
#include <gst/gst.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "motion/motion_stream.h"
#include "plugin.h"
#include "skeleton/retarget.h"

namespace {
using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Runs a pipeline `repeats` times; returns buffers per second through the element named "probe".
double pipelineFps(const std::string& launch, int repeats, guint64& frames) {
  frames = 0;
  const auto t0 = Clock::now();
  for (int r = 0; r < repeats; ++r) {
    GstElement* p = gst_parse_launch(launch.c_str(), nullptr);
    GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
    gst_element_set_state(p, GST_STATE_PLAYING);
    GstBus* bus = gst_element_get_bus(p);
    GstMessage* m = gst_bus_timed_pop_filtered(bus, GST_CLOCK_TIME_NONE,
                                               static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      std::fprintf(stderr, "pipeline error\n");
      std::exit(1);
    }
    gst_message_unref(m);
    GstStructure* stats = nullptr;
    g_object_get(sink, "stats", &stats, nullptr);
    guint64 rendered = 0;
    gst_structure_get_uint64(stats, "rendered", &rendered);
    frames += rendered;
    gst_structure_free(stats);
    gst_object_unref(bus);
    gst_object_unref(sink);
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  }
  return frames / seconds(t0, Clock::now());
}

struct Skate {
  int contacts = 0;
  double drift = 0;  // metres, summed over contacts: how far the output ankle moved while planted
};

// Contacts come from the source itself with strict thresholds (heel down and nearly still in the
// mocap), so the measure does not depend on the lock's own detector.
Skate footSkate(const at::SkeletonSequence& seq, const at::BoneLengths& target, bool lock) {
  at::RetargetOptions o;
  o.footLock = lock;
  at::Retargeter r(target, o);
  at::FootContactOptions strict;
  strict.heightFraction = 0.03;
  strict.speedFraction = 0.15;
  at::FootContactDetector truth(*seq.layout, at::measureBoneLengths(seq.frames[0]).legLength(), strict);
  Skate s;
  std::array<bool, 2> was = {false, false};
  std::array<Eigen::Vector3d, 2> prev;
  for (const auto& f : seq.frames) {
    const at::Skeleton out = r.process(f, 1.0 / seq.fps);
    const at::FootContacts c = truth.update(f, 1.0 / seq.fps);
    for (int side = 0; side < 2; ++side) {
      const Eigen::Vector3d a = out.position[out.layout->indexOf(side ? at::Landmark::RAnkle : at::Landmark::LAnkle)];
      const bool planted = c.planted[side];
      if (planted && !was[side]) ++s.contacts;
      if (planted && was[side]) s.drift += std::hypot(a.x() - prev[side].x(), a.z() - prev[side].z());
      was[side] = planted;
      prev[side] = a;
    }
  }
  return s;
}
}  // namespace

int benchMain(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  const char* env = std::getenv("ACTIONTRANSFER_DATA");
  const std::string data = argc > 1 ? argv[1] : env ? env : AT_DEFAULT_DATA;
  const std::string walk = data + "/mocap/cmu/131_01.bvh";
  const std::string target = data + "/makehuman/makehuman/data/poses/tpose.bvh";

  // Library alone.
  auto t0 = Clock::now();
  const int parseRepeats = 10;
  at::SkeletonSequence seq;
  for (int i = 0; i < parseRepeats; ++i) seq = at::readMotionFile(walk);
  const double parseFps = parseRepeats * seq.frames.size() / seconds(t0, Clock::now());
  const at::BoneLengths tgt = at::measureBoneLengths(at::readMotionFrame(target, 0));
  at::Retargeter r(tgt);
  t0 = Clock::now();
  const int retargetRepeats = 50;
  for (int i = 0; i < retargetRepeats; ++i) {
    r.reset();
    for (const auto& f : seq.frames) r.process(f, 1.0 / seq.fps);
  }
  const double retargetFps = retargetRepeats * seq.frames.size() / seconds(t0, Clock::now());

  // Through GStreamer.
  guint64 frames = 0;
  const double gstFps = pipelineFps("filesrc location=" + walk + " ! motionparse ! skelretarget target-skeleton=" + target +
                                        " ! fakesink name=sink sync=false",
                                    20, frames);

  std::printf("motion chain on %s (%zu frames at %.0f fps)\n", walk.c_str(), seq.frames.size(), seq.fps);
  std::printf("  parse BVH -> smpl-24 (library):           %10.0f frames/s\n", parseFps);
  std::printf("  retarget with foot lock (library):        %10.0f frames/s\n", retargetFps);
  std::printf("  motionparse ! skelretarget (GStreamer):   %10.0f frames/s (%" G_GUINT64_FORMAT " frames)\n", gstFps, frames);

  const std::string man = data + "/multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc";
  for (const std::string& t : {target, man}) {
    const at::BoneLengths tb = at::measureBoneLengths(at::readMotionFrame(t, 0));
    std::printf("foot skate onto %s: output ankle drift while the source foot is planted\n", t.c_str());
    for (const char* clip : {"131_01.bvh", "131_03.bvh", "02_01.bvh", "07_03_daz.bvh", "16_15_daz.bvh"}) {
      const at::SkeletonSequence s = at::readMotionFile(data + "/mocap/cmu/" + clip);
      const Skate with = footSkate(s, tb, true), without = footSkate(s, tb, false);
      std::printf("  %-14s contacts %3d   lock off %6.1f mm/contact   lock on %6.1f mm/contact\n", clip, without.contacts,
                  1000 * without.drift / std::max(1, without.contacts), 1000 * with.drift / std::max(1, with.contacts));
    }
  }
  return 0;
}
