// actiontransfer transfer --target DIR --motion FILE_OR_VIDEO -o OUT: the product's main job, as
// one GStreamer pipeline (motionparse or poseestimate -> skelretarget -> smplposegen ->
// smplrender -> encoder), with a progress line.
#include <gst/gst.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli.h"
#include "target/target_profile.h"

namespace {

const char* kTransferUsage =
    "Usage: actiontransfer transfer --target DIR --motion FILE -o OUT [OPTIONS]\n"
    "\n"
    "Renders the target (a profile from 'actiontransfer target') performing a motion: a motion\n"
    "file (BVH, TRC, JSON) or a video of someone moving. By default in the main photo's camera,\n"
    "over that photo without the person, the feet starting where the target stood.\n"
    "\n"
    "Options:\n"
    "  --target DIR         the target profile\n"
    "  --motion FILE        BVH, TRC, actiontransfer JSON, or a video (anything decodebin plays)\n"
    "  -o OUT               .mp4 (H.264), .webm (VP8), .mkv (H.264), or a PNG pattern with %d (RGBA\n"
    "                       when the background is transparent)\n"
    "  --background B       plate (default), transparent, #RRGGBB, or an image file\n"
    "  --size WxH           output size (default: the main photo's)\n"
    "  --fps N              output frame rate (default 30)\n"
    "\n"
    "Example:\n"
    "  actiontransfer transfer --target man.target --motion 131_01.bvh -o walk.mp4\n";

bool endsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

std::string inQuotes(const std::string& s) { return "\"" + s + "\""; }

}  // namespace

int cmdTransfer(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2, {"--target", "--motion", "--output", "--background", "--size", "--fps"}, {},
                           kTransferUsage);
  const std::string target = a.get("--target"), motion = a.get("--motion"), background = a.get("--background", "plate");
  const std::string out = a.outputs.empty() ? "" : a.outputs.back(), size = a.get("--size");
  const int fps = std::atoi(a.get("--fps", "30").c_str());
  if (target.empty() || motion.empty() || out.empty()) usageError("transfer needs --target, --motion and -o", kTransferUsage);
  if (fps < 1 || fps > 240) usageError("--fps must be 1..240", kTransferUsage);
  at::loadTargetProfile(target);  // a clear error before anything runs
  if (!std::filesystem::exists(motion)) throw std::runtime_error(motion + ": no such file");

  // The source: motion files through motionparse, anything else is a video.
  const std::string ext = std::filesystem::path(motion).extension().string();
  const bool motionFile = ext == ".bvh" || ext == ".trc" || ext == ".json";
  std::string line = "filesrc location=" + inQuotes(motion) +
                     (motionFile ? " ! motionparse" : " ! decodebin ! videoconvert ! poseestimate");
  line += " ! skelretarget target=" + inQuotes(target) + " ! smplposegen target=" + inQuotes(target) +
          " ! smplrender name=render target=" + inQuotes(target);
  if (background != "plate") line += " background=" + inQuotes(background);
  std::string caps = "video/x-raw,framerate=" + std::to_string(fps) + "/1";
  if (!size.empty()) {
    const auto x = size.find('x');
    if (x == std::string::npos) usageError("--size wants WxH", kTransferUsage);
    caps += ",width=" + std::to_string(std::stoi(size.substr(0, x))) + ",height=" + std::to_string(std::stoi(size.substr(x + 1)));
  }
  line += " ! " + caps + " ! queue max-size-buffers=4 ! videoconvert";
  if (endsWith(out, ".mp4") || endsWith(out, ".mkv"))
    line += " ! video/x-raw,format=I420 ! x264enc speed-preset=veryfast ! h264parse ! " +
            std::string(endsWith(out, ".mp4") ? "mp4mux" : "matroskamux") + " ! filesink location=" + inQuotes(out);
  else if (endsWith(out, ".webm"))
    line += " ! vp8enc deadline=1 cpu-used=8 ! webmmux ! filesink location=" + inQuotes(out);
  else if (out.find('%') != std::string::npos && endsWith(out, ".png"))
    line += " ! video/x-raw,format=RGBA ! pngenc ! multifilesink location=" + inQuotes(out);
  else
    usageError("-o: .mp4, .webm, .mkv, or a PNG pattern with %d", kTransferUsage);

  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch(line.c_str(), &err);
  if (!pipeline) {
    const std::string m = err ? err->message : "cannot build the pipeline";
    g_clear_error(&err);
    throw std::runtime_error(m);
  }
  GstElement* render = gst_bin_get_by_name(GST_BIN(pipeline), "render");
  GstPad* pad = gst_element_get_static_pad(render, "src");
  guint64 frames = 0;
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, countBuffer, &frames, nullptr);
  gst_object_unref(pad);
  const auto start = std::chrono::steady_clock::now();
  // Progress: frames so far, speed, and what is left by the source's position and duration.
  const bool ok = runPipeline(pipeline, [&] {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    gint64 position = -1, duration = -1;
    gst_element_query_position(render, GST_FORMAT_TIME, &position);
    gst_element_query_duration(pipeline, GST_FORMAT_TIME, &duration);
    const double speed = seconds > 0 ? frames / seconds : 0;
    std::fprintf(stderr, "\r%6llu frames  %5.1f fps", static_cast<unsigned long long>(frames), speed);
    if (duration > 0 && position > 0)
      std::fprintf(stderr, "  %3.0f%%  %4.0f s left ", 100.0 * position / duration,
                   seconds * (static_cast<double>(duration) / position - 1));
  });
  std::fprintf(stderr, "\n");
  gst_object_unref(render);
  gst_object_unref(pipeline);
  if (!ok) return 1;
  std::printf("%s: %llu frames\n", out.c_str(), static_cast<unsigned long long>(frames));
  return 0;
}

const char* transferUsage() { return kTransferUsage; }
