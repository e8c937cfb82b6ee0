// actiontransfer transfer --target DIR --motion FILE_OR_VIDEO -o OUT: the product's main job, as
// one GStreamer pipeline (motionparse or poseestimate -> skelretarget -> smplposegen ->
// smplrender -> encoder), with a progress line.
#include <gst/gst.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "cli.h"
#include "target/calibration.h"
#include "target/target_profile.h"

namespace {

const char* kTransferUsage =
    "Usage: actiontransfer transfer --target DIR --motion FILE -o OUT [OPTIONS]\n"
    "       actiontransfer transfer PHOTO... --motion FILE -o OUT [OPTIONS]   (one shot)\n"
    "\n"
    "Renders the target (a profile from 'actiontransfer target') performing a motion: a motion\n"
    "file (BVH, TRC, JSON) or a video of someone moving. By default in the main photo's camera,\n"
    "over that photo without the person, the feet starting where the target stood. Given photos\n"
    "instead of --target, builds the profile first (into OUT's name + .target, kept for reuse;\n"
    "the options of 'actiontransfer target' apply).\n"
    "\n"
    "Options:\n"
    "  --target DIR         the target profile\n"
    "  --motion FILE        BVH, TRC, actiontransfer JSON, or a video (anything decodebin plays)\n"
    "  -o OUT               .mp4 (H.264), .webm (VP8), .mkv (H.264), or a PNG pattern with %d (RGBA\n"
    "                       when the background is transparent)\n"
    "  --background B       plate (default), transparent, #RRGGBB, or an image file\n"
    "  --size WxH           output size (default: the main photo's)\n"
    "  --fps N              output frame rate (default 30)\n"
    "  --calibration FILE   with --camera: render in that calibrated camera (its size), the motion\n"
    "                       kept where it is in the calibration's world (no re-anchoring: a TRC of\n"
    "                       the target's own keypoints overlays the real frames)\n"
    "  --camera NAME        the calibration's camera to render in\n"
    "  --calibration-up AX  z (default; a Z-up lab such as Pose2Sim's) or y\n"
    "\n"
    "Examples:\n"
    "  actiontransfer transfer --target man.target --motion 131_01.bvh -o walk.mp4\n"
    "  actiontransfer transfer front.jpg side.jpg back.jpg --motion dance.mp4 -o me_dancing.mp4\n"
    "  actiontransfer transfer --target man.target --motion balancing.trc --calibration Calib.toml --camera cam03 -o cam03.mp4\n";

bool endsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

std::string inQuotes(const std::string& s) { return "\"" + s + "\""; }

}  // namespace

int cmdTransfer(int argc, char** argv) {
  std::vector<std::string> withValue = {"--target", "--motion", "--output", "--background", "--size", "--fps", "--camera"};
  for (const std::string& o : targetOptions()) withValue.push_back(o);
  const Args a = parseArgs(argc, argv, 2, withValue, {"--no-shape"}, kTransferUsage, true);
  std::string target = a.get("--target");
  const std::string motion = a.get("--motion"), background = a.get("--background", "plate");
  const std::string out = a.outputs.empty() ? "" : a.outputs.back(), size = a.get("--size");
  const std::string calibration = a.get("--calibration"), cameraName = a.get("--camera");
  const int fps = std::atoi(a.get("--fps", "30").c_str());
  if (motion.empty() || out.empty()) usageError("transfer needs --motion and -o", kTransferUsage);
  if (target.empty() == a.positional.empty()) usageError("transfer needs --target DIR or photos of the target (not both)", kTransferUsage);
  if (fps < 1 || fps > 240) usageError("--fps must be 1..240", kTransferUsage);
  if (!cameraName.empty() && calibration.empty()) usageError("--camera needs --calibration", kTransferUsage);
  if (!target.empty()) at::loadTargetProfile(target);  // a clear error before anything runs
  if (!std::filesystem::exists(motion)) throw std::runtime_error(motion + ": no such file");
  if (target.empty()) {  // the one-shot form: the profile first, next to the output
    target = std::filesystem::path(out).replace_extension(".target").string();
    if (out.find('%') != std::string::npos) target = (std::filesystem::path(out).parent_path() / "target.target").string();
    makeTarget(a.positional, a, target, kTransferUsage);
  }
  std::optional<at::Camera> camera;
  if (!cameraName.empty()) {
    std::vector<at::CalibratedCamera> cams = at::readCalibration(calibration);
    if (a.get("--calibration-up", "z") == "z") at::calibrationToYUp(cams);
    camera = at::calibratedCamera(cams, cameraName, calibration).camera;
  }

  // The source: motion files through motionparse, anything else is a video.
  const std::string ext = std::filesystem::path(motion).extension().string();
  const bool motionFile = ext == ".bvh" || ext == ".trc" || ext == ".json";
  std::string line = "filesrc location=" + inQuotes(motion) +
                     (motionFile ? " ! motionparse" : " ! decodebin ! videoconvert ! poseestimate");
  line += " ! skelretarget target=" + inQuotes(target);
  // In a calibration's world a motion keeps its own place (the target's own keypoints overlay the
  // real frames); otherwise the feet start where the target stood.
  if (camera && motionFile) line += " start-position=\"\"";
  line += " ! smplposegen target=" + inQuotes(target) + " ! smplrender name=render target=" + inQuotes(target);
  if (background != "plate") line += " background=" + inQuotes(background);
  std::string caps = "video/x-raw,framerate=" + std::to_string(fps) + "/1";
  int width = 0, height = 0;
  if (!size.empty()) {
    const auto x = size.find('x');
    if (x == std::string::npos) usageError("--size wants WxH", kTransferUsage);
    width = std::atoi(size.substr(0, x).c_str());
    height = std::atoi(size.substr(x + 1).c_str());
    if (width < 16 || height < 16 || width > 7680 || height > 7680) usageError("--size: 16..7680 pixels each way", kTransferUsage);
  }
  if (camera) {
    if (width) {  // the calibrated camera's intrinsics scaled to the asked size
      camera = at::resizedCamera(*camera, width, height);
    } else {
      width = camera->width, height = camera->height;
    }
    line += " intrinsics=" + cameraIntrinsics(*camera) + " extrinsics=" + cameraExtrinsics(*camera);
  }
  if (width) caps += ",width=" + std::to_string(width) + ",height=" + std::to_string(height);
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
