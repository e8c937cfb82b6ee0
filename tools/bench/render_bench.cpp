// Benchmark of rendering: the renderer alone on each GL backend (frames/s with read-back, at
// 640x480 and 1280x720; edge anti-aliasing and 4x MSAA), smplrender in a pipeline, the whole
// BVH -> H.264 pipeline at 720p against its stages alone (the renderer, x264 on the same frames),
// and resident memory over a long looped input.
// Usage: render_bench [--minutes M] [--skip-memory] [--renderer-only] [--plugins DIR]
//   --renderer-only  the renderer alone and nothing after it
//   --plugins DIR  the pipelines with the elements from DIR (another build's plugins/), for figures
//                  before and after a change in the same run (the renderer alone is this build's)
//   (data: $ACTIONTRANSFER_DATA, model: $ACTIONTRANSFER_MODEL)
#include "bench_main.h"
#include "../encoder.h"
#include "pipeline_timing.h"
#include <gst/gst.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "body/model_file.h"
#include "plugin.h"
#include "common/camera.h"
#include "render/body_framing.h"
#include "render/gl_context.h"
#include "render/mesh_renderer.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void rendererAlone(const at::BodyModel& m) {
  for (at::GlBackend b : {at::GlBackend::Egl, at::GlBackend::OSMesa}) {
    auto context = at::createGlContext(b);
    at::MeshRenderer r(*context, m, m.defaultShape());
    std::printf("%s\n", context->description().c_str());
    for (auto size : {std::make_pair(640, 480), std::make_pair(1280, 720)}) {
      // Texture mode with and without a target's views (three, 1024-texel, as from three photos:
      // each texel blends the three and the fused atlas), with the edge anti-aliasing (the
      // default) and with 4x MSAA; IUV (never anti-aliased).
      for (int variant = 0; variant < 4; ++variant) {
        const at::RenderMode mode = variant == 3 ? at::RenderMode::Iuv : at::RenderMode::Texture;
        const bool views = variant == 1;
        const at::Antialias antialias = variant == 2 ? at::Antialias::Multisample : at::Antialias::Edge;
        at::BodyPose pose = at::restPose();
        const Eigen::Vector3d translation(0, 0.95, 0);
        const at::Vertices skin = at::skin(m, r.shapedVertices(), r.restJoints(),
                                           at::forwardKinematics(m, r.restJoints(), pose, translation), pose);
        const at::Camera cam = at::cameraFramingBody(size.first, size.second, skin, Eigen::Vector3d::UnitZ());
        std::vector<at::AppearanceView> appearance;
        if (views)
          for (const Eigen::Vector3d& facing : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, -1)}) {
            at::AppearanceView v;
            v.rgba = cv::Mat(1024, 1024, CV_8UC4, cv::Scalar(200, 150, 100, 255));
            v.pose = pose;
            v.translation = translation;
            v.camera = at::cameraFramingBody(size.first, size.second, skin, facing);
            appearance.push_back(v);
          }
        r.setAppearanceViews(appearance);
        at::RenderSettings s;
        s.mode = mode;
        s.antialias = antialias;
        std::vector<std::uint8_t> pixels(static_cast<size_t>(size.first) * size.second * 4);
        for (int i = 0; i < 5; ++i) r.render(pose, translation, cam, s, at::PixelOrder::RGBA, pixels.data(), size.first * 4);
        const int frames = 150;
        const auto t = Clock::now();
        for (int i = 0; i < frames; ++i) {
          pose[18] = Eigen::Vector3d(0, -0.01 * i, 0);
          pose[4] = Eigen::Vector3d(0.005 * i, 0, 0);
          r.render(pose, translation, cam, s, at::PixelOrder::RGBA, pixels.data(), size.first * 4);
        }
        const double sec = since(t);
        std::printf("  renderer %-6s %-7s %4dx%-4d %6.1f frames/s (%.2f ms per frame, %s%s)\n", at::glBackendName(b),
                    at::renderModeName(mode), size.first, size.second, frames / sec, 1000 * sec / frames,
                    mode == at::RenderMode::Iuv ? "no anti-aliasing"
                    : antialias == at::Antialias::Multisample ? "4x MSAA" : "edge anti-aliasing",
                    views ? ", 3 views" : "");
        r.setAppearanceViews({});
      }
    }
  }
}

// A BVH of the same motion repeated until it lasts `minutes` (the frames of a file, looped).
std::string loopedBvh(const std::string& source, double minutes, int& frames) {
  std::ifstream in(source);
  std::string line, header, motion;
  bool inMotion = false;
  double frameTime = 1.0 / 120;
  int count = 0;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("MOTION", 0) == 0) {
      inMotion = true;
      continue;
    }
    if (!inMotion) {
      header += line + "\n";
    } else if (line.rfind("Frames:", 0) == 0) {
    } else if (line.rfind("Frame Time:", 0) == 0) {
      frameTime = std::atof(line.c_str() + 11);
    } else if (!line.empty()) {
      motion += line + "\n";
      ++count;
    }
  }
  const int loops = std::max(1, static_cast<int>(minutes * 60 / (count * frameTime) + 0.999));
  frames = loops * count;
  const std::string path = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") + "/render_bench_loop.bvh";
  std::ofstream out(path);
  out << header << "MOTION\nFrames: " << frames << "\nFrame Time: " << frameTime << "\n";
  for (int i = 0; i < loops; ++i) out << motion;
  return path;
}

}  // namespace

int benchMain(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // figures as they come, also into a file
  double minutes = 10;
  bool memory = true, rendererOnly = false;
  std::string plugins;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--minutes") && i + 1 < argc) minutes = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--skip-memory")) memory = false;
    else if (!std::strcmp(argv[i], "--renderer-only")) rendererOnly = true;
    else if (!std::strcmp(argv[i], "--plugins") && i + 1 < argc) plugins = argv[++i];
    else throw std::runtime_error(std::string("unknown argument ") + argv[i] + " (see the usage at the top of render_bench.cpp)");
  }
  if (!plugins.empty()) {
    useElementsFrom(plugins);
  }
  gst_init(&argc, &argv);
  if (plugins.empty()) actiontransfer_register_static();
  else std::printf("pipelines with the elements from %s\n", plugins.c_str());
  const char* env = std::getenv("ACTIONTRANSFER_MODEL");
  const std::string modelPath = env ? env : AT_DEFAULT_MODEL;
  const char* data = std::getenv("ACTIONTRANSFER_DATA");
  const std::string walk = std::string(data ? data : AT_DEFAULT_DATA) + "/mocap/cmu/131_01.bvh";
  const at::BodyModel m = at::loadAnyBodyModel(modelPath);

  rendererAlone(m);
  if (rendererOnly) return 0;

  const std::string upstream = "filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen";
  std::printf("pipelines (131_01.bvh, 994 poses at 120/s; frames/s = output frames over wall time)\n");
  reportTiming("poses only: ... ! smplposegen ! fakesink", timePipeline(upstream + " ! identity name=probe ! fakesink"));
  for (const char* size : {"width=640,height=480", "width=1280,height=720"}) {
    reportTiming((std::string("smplrender at 120/s, ") + size + " ! fakesink").c_str(),
                 timePipeline(upstream + " ! smplrender name=probe ! video/x-raw," + size + ",framerate=120/1 ! fakesink"));
  }
  // The whole BVH -> 720p H.264 pipeline as transfer runs it (smplrender's own I420 into the
  // encoder's queue, x264Encoder: half the cores) against the renderer alone making the same I420
  // frames, both at 30/s, run in turn 5 times (DESIGN.md's target: the whole pipeline at 0.9 of
  // the renderer or better).
  {
    const std::string rendered = upstream + " ! smplrender name=probe ! video/x-raw,width=1280,height=720,framerate=30/1,format=I420";
    const std::string muxed = " ! h264parse ! mp4mux ! filesink location=/dev/null";
    const PairedTimings pairs = pairedPipelines(rendered + " ! fakesink", rendered + " ! queue max-size-buffers=4 ! " + x264Encoder() + muxed);
    const PipelineTiming alone = pairs.medianA(), whole = pairs.medianB();
    const PipelineTiming ownThreads = medianPipeline(rendered + " ! queue max-size-buffers=4 ! x264enc speed-preset=veryfast" + muxed);
    // The encoder alone on the same frames: rendered once into a raw I420 file, read back from
    // the page cache (the file is 1.4 MB a frame).
    const std::string raw = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") + "/render_bench_" +
                            std::to_string(getpid()) + ".i420";
    const PipelineTiming made = timePipeline(rendered + " ! filesink location=" + raw);
    const PipelineTiming encoder =
        made.error.empty() ? medianPipeline("filesrc location=" + raw + " blocksize=1382400 ! rawvideoparse width=1280 height=720 "
                                            "format=i420 framerate=30/1 ! " + x264Encoder() + " name=probe ! h264parse "
                                            "! mp4mux ! filesink location=/dev/null")
                           : made;
    std::remove(raw.c_str());
    const std::string encoderName = x264Encoder().substr(std::string("x264enc ").size());
    if (!pairs.error.empty()) std::printf("  the renderer alone and the whole pipeline in turn: error: %s\n", pairs.error.c_str());
    reportTiming("median of 5: smplrender at 30/s, 1280x720 I420 ! fakesink", alone);
    reportTiming(("median of 3: x264 (" + encoderName + ") alone on those frames, 720p").c_str(), encoder);
    reportTiming(("median of 5: BVH -> 1280x720 30/s H.264 (" + encoderName + ") mp4").c_str(), whole);
    reportTiming("median of 3: the same with x264's own thread count", ownThreads);
    if (pairs.error.empty()) {
      std::printf("  the whole pipeline at %s of the renderer alone (%s after the first frame), run by run\n",
                  ratioText(pairs.ratios()).c_str(), ratioText(pairs.ratios(true)).c_str());
      if (ownThreads.error.empty())
        std::printf("  with x264's own thread count at %.2f of the renderer alone's median (%.2f after the first frame)\n",
                    ownThreads.fps() / alone.fps(), ownThreads.steadyFps() / alone.steadyFps());
      if (encoder.error.empty())
        std::printf("  the whole pipeline at %.2f of its slower stage alone (%.2f after the first frame), the medians\n",
                    whole.fps() / std::min(alone.fps(), encoder.fps()), whole.steadyFps() / std::min(alone.steadyFps(), encoder.steadyFps()));
    }
  }
  const std::string h264 = " ! smplrender name=probe ! video/x-raw,width=1280,height=720,framerate=30/1 ! queue max-size-buffers=4 ! videoconvert ! "
                           "video/x-raw,format=I420 ! x264enc speed-preset=%s ! mp4mux ! filesink location=/dev/null";
  for (const char* preset : {"medium", "veryfast", "superfast"}) {
    char line[512];
    std::snprintf(line, sizeof line, h264.c_str(), preset);
    reportTiming((std::string("BVH -> 1280x720 30/s H.264 (x264 speed-preset=") + preset + ") mp4").c_str(), timePipeline(upstream + line));
  }
  reportTiming("BVH -> 1280x720 30/s VP8 (deadline=1) webm",
               timePipeline(upstream + " ! smplrender name=probe ! video/x-raw,width=1280,height=720,framerate=30/1 ! queue max-size-buffers=4 ! videoconvert ! "
                                       "vp8enc deadline=1 cpu-used=8 threads=2 ! webmmux ! filesink location=/dev/null"));

  if (memory) {
    int frames = 0;
    const std::string looped = loopedBvh(walk, minutes, frames);
    std::printf("memory: %g minutes of input (%d poses, 131_01 looped) -> 640x480 30/s H.264\n", minutes, frames);
    const PipelineTiming r = timePipeline("filesrc location=" + looped +
                            " ! motionparse rest-frame=keep ! skelretarget target-model=default ! smplposegen ! smplrender "
                            "name=probe ! video/x-raw,width=640,height=480,framerate=30/1 ! videoconvert ! "
                            "video/x-raw,format=I420 ! x264enc speed-preset=superfast ! fakesink", "probe", 500);
    reportTiming("looped input, whole pipeline", r);
    reportMemory(r);
    std::remove(looped.c_str());
  }
  return 0;
}
