// Benchmark of the target step and of transfer: seconds to build a profile from 3 photos (frame 0
// of the three calibrated Pose2Sim cameras; with the calibration and without it), split into
// pose estimation, body fits, shape fit + clothing + texture (and without the shape fit, and
// without the clothing offsets); the texture's Brenner gradient against the
// number of views (1, 2, 3); and frames/s of the transfer pipeline with that profile (CMU walk
// -> the main photo's camera, at two output sizes); then the whole transfer pipeline as
// `actiontransfer transfer` runs it, median of 3 runs each: a BVH into the photo's 1080x1920
// camera as H.264, and the video path (the Sports2D clip at 640x360, two people and a phantom,
// to 640x480 H.264) against its stages alone (poseestimate; the renderer with the profile).
// Usage: target_bench [--transfer-only] [--minutes M] [--plugins DIR]
//   --transfer-only  only the transfer figures (a profile is still built, untimed)
//   --minutes M      also the video path on that clip joined to itself until it lasts M minutes,
//                    with the resident memory every 500 frames (flat is the target)
//   --plugins DIR    the elements from DIR (another build's plugins/) instead of this build's, for
//                    figures before and after a change in the same run
//   (data: $ACTIONTRANSFER_DATA, models: $ACTIONTRANSFER_MODEL, _PRIOR, _POSE_MODELS)
#include "bench_main.h"
#include "../encoder.h"
#include "pipeline_timing.h"
#include <gst/gst.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <unistd.h>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "body/model_file.h"
#include "eval/image_metrics.h"
#include "fit/pose_prior.h"
#include "plugin.h"
#include "target/calibration.h"
#include "target/target_builder.h"
#include "texture/uv_texture.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Photo {
  std::string name;
  cv::Mat rgb;
};

at::TargetBuild build(const at::BodyModel& m, const std::vector<Photo>& photos, const std::vector<at::CalibratedCamera>* cams,
                      const at::TargetBuildOptions& o, bool report) {
  const auto start = Clock::now();
  at::PoseTrackerOptions to;
  to.mask = true;
  to.smoothing = false;
  at::PoseTracker tracker(at::BlazePoseFiles::in(o.poseModelDir, o.variant), to);
  at::TargetBuilder builder(m, o);
  double perception = 0, fits = 0;
  for (const Photo& p : photos) {
    at::TargetViewInput in;
    in.name = in.photo = p.name;
    in.rgb = p.rgb;
    auto t = Clock::now();
    tracker.reset();
    in.landmarks = tracker.process(p.rgb, 0.0);
    perception += since(t);
    if (cams) in.camera = at::calibratedCamera(*cams, p.name, "calibration").camera;
    t = Clock::now();
    builder.addView(in);
    fits += since(t);
  }
  const auto t = Clock::now();
  at::TargetBuild b = builder.finish();
  const double finish = since(t);
  if (report)
    std::printf("  %zu photos%s: %.2f s (BlazePose %.2f s, body fits %.2f s, shape fit + refits + clothing + texture %.2f s); "
                "silhouette IoU %.3f -> %.3f, clothing fit %.2f s, seen %.0f%%\n",
                photos.size(), cams ? ", calibrated" : "", since(start), perception, fits, finish, b.silhouetteIouBefore,
                b.silhouetteIouAfter, b.clothingSeconds, 100 * b.coverage);
  return b;
}

double pipelineFps(const std::string& line, guint64& frames) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(line.c_str(), &err);
  if (!p) {
    std::fprintf(stderr, "pipeline: %s\n", err ? err->message : "?");
    g_clear_error(&err);
    return 0;
  }
  const auto start = Clock::now();
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* msg = gst_bus_timed_pop_filtered(bus, GST_CLOCK_TIME_NONE, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  const double seconds = since(start);
  if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) std::fprintf(stderr, "pipeline failed\n");
  gst_message_unref(msg);
  gst_object_unref(bus);
  GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  GstStructure* stats = nullptr;
  g_object_get(sink, "stats", &stats, nullptr);
  frames = 0;
  gst_structure_get_uint64(stats, "rendered", &frames);
  gst_structure_free(stats);
  gst_object_unref(sink);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return frames / seconds;
}

}  // namespace

int benchMain(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  bool transferOnly = false;
  double minutes = 0;
  std::string plugins;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--transfer-only")) transferOnly = true;
    else if (!std::strcmp(argv[i], "--minutes") && i + 1 < argc) minutes = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--plugins") && i + 1 < argc) plugins = argv[++i];
    else throw std::runtime_error(std::string("unknown argument ") + argv[i] + " (see the usage at the top of target_bench.cpp)");
  }
  if (!plugins.empty()) {
    useElementsFrom(plugins);
  }
  gst_init(&argc, &argv);
  if (plugins.empty()) actiontransfer_register_static();
  else std::printf("elements from %s\n", plugins.c_str());
  const std::string data = benchEnv("ACTIONTRANSFER_DATA", AT_DEFAULT_DATA);
  const std::string p2s = data + "/multiview/pose2sim_single";
  const std::string calibration = p2s + "/calibration/Calib_cams01-03.toml";
  std::vector<Photo> photos;
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    cv::VideoCapture video(p2s + "/videos/" + cam + ".mp4");
    cv::Mat bgr;
    if (!video.read(bgr)) {
      std::fprintf(stderr, "target_bench: cannot read %s/videos/%s.mp4\n", p2s.c_str(), cam);
      return 1;
    }
    Photo p{cam, {}};
    cv::cvtColor(bgr, p.rgb, cv::COLOR_BGR2RGB);
    photos.push_back(p);
  }
  const at::BodyModel m = at::loadAnyBodyModel(benchEnv("ACTIONTRANSFER_MODEL", AT_DEFAULT_MODEL));
  const at::PosePrior prior = at::loadPosePrior(benchEnv("ACTIONTRANSFER_PRIOR", AT_DEFAULT_PRIOR));
  std::vector<at::CalibratedCamera> cams = at::readCalibration(calibration);
  at::calibrationToYUp(cams);
  at::TargetBuildOptions o;
  o.poseModelDir = benchEnv("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS);
  o.prior = &prior;
  if (!transferOnly) {
    std::printf("target profile from frame 0 of Pose2Sim cam01..03 (1080x1920), atlas 1024 (target < 20 s):\n");
    build(m, photos, &cams, o, true);  // warm-up included in the figure: a user runs it once
    build(m, photos, &cams, o, true);
    build(m, photos, nullptr, o, true);
    o.fitShape = false;
    std::printf("  without the shape fit:\n");
    build(m, photos, &cams, o, true);
    o.fitShape = true;
    o.fitClothing = false;
    std::printf("  without the clothing offsets:\n");
    build(m, photos, &cams, o, true);
    o.fitClothing = true;

    std::printf("texture sharpness (Brenner gradient on the body's texels) against the number of views:\n");
    for (size_t n = 1; n <= photos.size(); ++n) {
      const std::vector<Photo> some(photos.begin(), photos.begin() + n);
      const at::TargetBuild b = build(m, some, &cams, o, false);
      std::printf("  %zu view%s: Brenner %.1f, seen %.0f%%, with the mirrored fill %.0f%%\n", n, n > 1 ? "s" : " ",
                  at::textureBrenner(b.texture, at::buildUvTexelMap(m, b.texture.cols)), 100 * b.coverage, 100 * b.mirroredCoverage);
    }
  }

  // Transfer with a profile: the CMU walk rendered in the main photo's camera over the plate.
  const at::TargetBuild b = build(m, {photos[0], photos[1]}, &cams, o, false);
  const std::string dir = (std::filesystem::temp_directory_path() / "target_bench.target").string();
  at::writeTarget(b, dir);
  std::printf("transfer (131_01.bvh, 120 Hz -> 30 fps, into cam01's view over the plate), whole pipeline to fakesink:\n");
  for (const char* size : {"width=540,height=960", "width=1080,height=1920"}) {
    guint64 frames = 0;
    const double fps = pipelineFps("filesrc location=" + data + "/mocap/cmu/131_01.bvh ! motionparse ! skelretarget target=" + dir +
                                       " ! smplposegen target=" + dir + " ! smplrender target=" + dir + " ! video/x-raw," + size +
                                       ",framerate=30/1 ! fakesink name=sink sync=false",
                                   frames);
    std::printf("  %s: %llu frames, %.1f fps\n", size, static_cast<unsigned long long>(frames), fps);
  }

  // The transfer command's pipeline (tools/cmd_transfer.cpp), to H.264 as it writes it.
  const std::string walk = "filesrc location=" + data + "/mocap/cmu/131_01.bvh ! motionparse framerate=30/1";
  const std::string tail = " ! skelretarget target=" + dir + " trajectory=fit ! smplposegen target=" + dir +
                           " ! smplrender name=probe target=" + dir;
  const std::string h264 = " ! queue max-size-buffers=4 ! videoconvert ! video/x-raw,format=I420 ! " + x264Encoder() +
                           " ! h264parse ! mp4mux ! filesink location=/dev/null";
  std::printf("transfer as the command runs it, median of 3 runs:\n");
  reportTiming("131_01.bvh -> 1080x1920 30/s H.264 (the photo's camera)",
               medianPipeline(walk + tail + " ! video/x-raw,framerate=30/1,width=1080,height=1920" + h264));
  // The same with the fused texture alone: what the views' blend costs (two views here).
  reportTiming("the same, appearance=fused (no view-dependent blend)",
               medianPipeline(walk + tail + " appearance=fused ! video/x-raw,framerate=30/1,width=1080,height=1920" + h264));
  // The video path: the Sports2D clip scaled to 640 pixels across, as a phone video of a laptop
  // user would be, encoded once into a temporary file.
  const std::string clip = (std::filesystem::temp_directory_path() / ("target_bench_sports2d_640_" + std::to_string(getpid()) + ".mp4")).string();
  const PipelineTiming made = timePipeline("filesrc location=" + data + "/video/sports2d/demo.mp4 ! decodebin ! videoconvert ! videoscale "
                                           "! video/x-raw,width=640,height=360 ! videoconvert ! video/x-raw,format=I420 "
                                           "! x264enc threads=1 speed-preset=veryfast name=probe ! mp4mux ! filesink location=" + clip);
  if (!made.error.empty()) {
    std::printf("  the 640x360 clip: error: %s\n", made.error.c_str());
    return 1;
  }
  auto videoFrom = [](const std::string& file) {
    return "filesrc location=" + file + " ! decodebin ! videoconvert ! poseestimate layout=smpl-24";
  };
  const std::string video = videoFrom(clip);
  // ... and on to the target's video as transfer makes it.
  auto wholePath = [&](const std::string& file) {
    return videoFrom(file) + " ! queue max-size-buffers=4 max-size-bytes=0 max-size-time=0" + tail +
           " ! video/x-raw,framerate=30/1,width=640,height=480" + h264;
  };
  const PipelineTiming pose = medianPipeline(video + " name=probe ! application/x-skeleton ! fakesink");
  reportTiming("Sports2D 640x360: poseestimate alone (full, everybody)", pose);
  const PipelineTiming render = medianPipeline(walk + tail + " ! video/x-raw,framerate=30/1,width=640,height=480 ! fakesink");
  reportTiming("the renderer alone: 131_01.bvh -> 640x480 ! fakesink", render);
  const PipelineTiming whole = medianPipeline(wholePath(clip));
  reportTiming("Sports2D 640x360 -> 640x480 H.264, the whole path", whole);
  if (whole.error.empty() && pose.error.empty() && render.error.empty())
    std::printf("  the whole path at %.2f of its slower stage alone (%.2f after the first frame)\n",
                whole.fps() / std::min(pose.fps(), render.fps()), whole.steadyFps() / std::min(pose.steadyFps(), render.steadyFps()));
  if (minutes > 0) {
    // The clip's H.264 joined to itself (concat of demuxed copies, no re-encoding): one long
    // video whose timestamps run on, as a user's 10-minute phone video would.
    const int copies = std::max(1, static_cast<int>(std::ceil(minutes * 60 / (made.frames / 30.0))));  // 30 frames/s
    const std::string longClip = clip + ".long.mp4";
    std::string join = "concat name=c ! h264parse ! mp4mux ! filesink location=" + longClip;
    for (int i = 0; i < copies; ++i) join += " filesrc location=" + clip + " ! qtdemux ! h264parse ! c.";
    const PipelineTiming joined = timePipeline(join, "c");
    std::printf("the video path over %g minutes (the clip %d times, %llu frames):\n", minutes, copies,
                static_cast<unsigned long long>(joined.frames));
    const PipelineTiming longRun = timePipeline(wholePath(longClip), "probe", 500);
    reportTiming("Sports2D 640x360 looped -> 640x480 H.264, the whole path", joined.error.empty() ? longRun : joined);
    reportMemory(longRun);
    std::filesystem::remove(longClip);
  }
  std::filesystem::remove(clip);
  std::filesystem::remove_all(dir);
  return 0;
}
