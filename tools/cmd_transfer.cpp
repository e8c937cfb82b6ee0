// actiontransfer transfer --target DIR --motion FILE_OR_VIDEO -o OUT: the product's main job, as
// one GStreamer pipeline (motionparse or poseestimate -> skelretarget -> smplposegen ->
// smplrender -> encoder), with a progress line.
#include <gst/gst.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "cli.h"
#include "encoder.h"
#include "perception/people_tracker.h"
#include "target/calibration.h"
#include "target/target_profile.h"

namespace {

const char* kTransferUsage =
    "Usage: actiontransfer transfer --target DIR --motion FILE -o OUT [OPTIONS]\n"
    "       actiontransfer transfer PHOTO|VIDEO... --motion FILE -o OUT [OPTIONS]   (one shot)\n"
    "\n"
    "Renders the target (a profile from 'actiontransfer target') performing a motion: a motion\n"
    "file (BVH, TRC, JSON) or a video of someone moving. By default in the main photo's camera,\n"
    "over that photo without the person, the feet starting where the target stood. Given photos\n"
    "or videos of the target instead of --target, builds the profile first (into OUT's name +\n"
    ".target, kept for reuse; the options of 'actiontransfer target' apply, --target-person for\n"
    "its --person).\n"
    "\n"
    "Options:\n"
    "  --target DIR         the target profile\n"
    "  --motion FILE        BVH, TRC, actiontransfer JSON, or a video (anything decodebin plays)\n"
    "  -o OUT               .mp4 (H.264), .webm (VP8), .mkv (H.264), or a PNG pattern with %d (RGBA\n"
    "                       when the background is transparent)\n"
    "  --background B       plate (default), transparent, #RRGGBB, or an image file\n"
    "  --format F           mp4, webm or mkv whatever -o is called (-o /dev/stdout --format mkv)\n"
    "  --size WxH           output size (default: the main photo's)\n"
    "  --fps N              output frame rate (default 30)\n"
    "  --trajectory T       fit (default): the motion starts where the target stood, on its floor,\n"
    "                       turned to face as it did, and stays where the photo's camera sees the\n"
    "                       whole body (steps that would leave the picture shorten near its edge);\n"
    "                       keep: the motion's own path and heading (default with --camera);\n"
    "                       in-place: as fit, without travel (the pelvis stays put)\n"
    "  --calibration FILE   with --camera: render in that calibrated camera (its size), the motion\n"
    "                       kept where it is in the calibration's world (no re-anchoring: a TRC of\n"
    "                       the target's own keypoints overlays the real frames)\n"
    "  --camera NAME        the calibration's camera to render in\n"
    "  --calibration-up AX  z (default; a Z-up lab such as Pose2Sim's) or y\n"
    "  --motion-camera NAME for a motion video: the calibration's camera that filmed it (the motion\n"
    "                       is then placed in the calibration's world)\n"
    "  --motion-fov DEG     for a motion video from an uncalibrated camera: its diagonal field of view\n"
    "                       (default 79.5, a phone's main camera); the floor is found from the feet\n"
    "  --person P           for a motion video with several people: largest (default), the number\n"
    "                       skeletonoverlay shows, or x,y (a pixel of the person where first seen)\n"
    "  --fused-texture      the target's one fused texture from every direction, not each part from\n"
    "                       the photos or keyframes that saw it from nearest the camera's direction\n"
    "\n"
    "Examples:\n"
    "  actiontransfer transfer --target man.target --motion 131_01.bvh -o walk.mp4\n"
    "  actiontransfer transfer front.jpg side.jpg back.jpg --motion dance.mp4 -o me_dancing.mp4\n"
    "  actiontransfer transfer --target man.target --motion balancing.trc --calibration Calib.toml --camera cam03 -o cam03.mp4\n";

bool endsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}


}  // namespace

int cmdTransfer(int argc, char** argv) {
  std::vector<std::string> withValue = {"--target", "--motion", "--output", "--background", "--size", "--fps", "--camera",
                                        "--format", "--trajectory", "--motion-camera", "--motion-fov", "--person"};
  for (const std::string& o : targetOptions()) withValue.push_back(o);
  const Args a = parseArgs(argc, argv, 2, withValue, {"--no-shape", "--no-clothing", "--no-pose-refinement", "--no-matte", "--no-learned-plate",
                                                      "--fused-texture"},
                            kTransferUsage, true);
  std::string target = a.get("--target");
  const std::string motion = a.get("--motion"), background = a.get("--background", "plate");
  const std::string out = a.outputs.empty() ? "" : a.outputs.back(), size = a.get("--size");
  const std::string calibration = a.get("--calibration"), cameraName = a.get("--camera");
  const int fps = std::atoi(a.get("--fps", "30").c_str());
  if (motion.empty() || out.empty()) usageError("transfer needs --motion and -o", kTransferUsage);
  if (target.empty() == a.positional.empty()) usageError("transfer needs --target DIR or photos of the target (not both)", kTransferUsage);
  if (fps < 1 || fps > 240) usageError("--fps must be 1..240", kTransferUsage);
  if (!cameraName.empty() && calibration.empty()) usageError("--camera needs --calibration", kTransferUsage);
  const std::string motionCamera = a.get("--motion-camera"), motionFov = a.get("--motion-fov");
  if (!motionCamera.empty() && calibration.empty()) usageError("--motion-camera needs --calibration", kTransferUsage);
  if (!motionFov.empty()) {
    char* end = nullptr;
    const double fov = std::strtod(motionFov.c_str(), &end);
    if (end == motionFov.c_str() || *end || !(fov >= 10 && fov <= 170))
      usageError("--motion-fov: a diagonal field of view of 10..170 degrees", kTransferUsage);
  }
  std::optional<at::TargetProfile> profile;
  if (!target.empty()) profile = at::loadTargetProfile(target);  // a clear error before anything runs
  if (!std::filesystem::exists(motion)) throw std::runtime_error(motion + ": no such file");
  if (std::filesystem::is_regular_file(motion) && std::filesystem::file_size(motion) == 0)
    throw PipelineFailure(motion + ": empty file");
  // The container: by -o's name, or --format for a name that has none (/dev/stdout).
  std::string format = a.get("--format");
  if (format.empty()) {
    for (const char* e : {"mp4", "webm", "mkv"})
      if (endsWith(out, std::string(".") + e)) format = e;
    if (out.find('%') != std::string::npos && endsWith(out, ".png")) format = "png";
  }
  if (format != "mp4" && format != "webm" && format != "mkv" && format != "png")
    usageError("-o " + out + ": name it .mp4, .webm, .mkv or a PNG pattern with %d, or say --format mp4|webm|mkv",
               kTransferUsage);
  if (format == "png" && out.find('%') == std::string::npos) usageError("-o: a PNG output is a pattern with %d", kTransferUsage);
  std::vector<std::string> inputs = a.positional;
  if (!target.empty()) inputs = filesInFolder(target);
  inputs.insert(inputs.end(), {motion, calibration, background});
  OutputFile output(out, inputs);  // fails now if the place cannot be written
  if (target.empty()) {  // the one-shot form: the profile first, next to the output
    target = std::filesystem::path(out).replace_extension(".target").string();
    if (out.find('%') != std::string::npos) target = (std::filesystem::path(out).parent_path() / "target.target").string();
    makeTarget(a.positional, a, target, kTransferUsage);
    profile = at::loadTargetProfile(target);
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
  if (motionFile && (!motionCamera.empty() || !motionFov.empty()))
    usageError("--motion-camera and --motion-fov are for a motion video, not " + motion, kTransferUsage);
  // A motion file is resampled to the output's rate where it is read: the retargeting and the
  // fit then work on the poses that are drawn (a 120 Hz capture into 30 frames/s: a quarter).
  // A video faster than the output (a 60 fps phone clip into 30 frames/s) is dropped to the
  // output's rate before the pose estimation: the frames never drawn are never estimated.
  std::string line = "filesrc name=input location=" + inQuotes(motion) +
                     (motionFile ? " ! motionparse framerate=" + std::to_string(fps) + "/1"
                                 : " ! decodebin name=decode ! videorate drop-only=true max-rate=" + std::to_string(fps) +
                                       " ! videoconvert ! poseestimate layout=smpl-24");
  if (!motionCamera.empty()) {
    at::calibratedCamera(at::readCalibration(calibration), motionCamera, calibration);  // a clear error now
    line += " calibration=" + inQuotes(calibration) + " camera=" + inQuotes(motionCamera) +
            " calibration-up=" + a.get("--calibration-up", "z");
  }
  if (!motionFov.empty()) line += " fov=" + motionFov;
  if (!a.get("--person").empty()) {
    if (motionFile) usageError("--person is for a motion video, not " + motion, kTransferUsage);
    try {
      at::PersonChoice::parse(a.get("--person"));
    } catch (const std::invalid_argument& e) {
      usageError(std::string("--") + e.what(), kTransferUsage);
    }
    line += " person=" + inQuotes(a.get("--person"));
  }
  // A video's pose estimation runs in its own thread, beside the fit and the render (and the
  // encoder after the next queue): on two cores the stages overlap instead of taking turns.
  if (!motionFile) line += " ! queue max-size-buffers=4 max-size-bytes=0 max-size-time=0";
  line += " ! skelretarget target=" + inQuotes(target);
  // In a calibration's world a motion keeps its own place (the target's own keypoints overlay the
  // real frames); otherwise the feet start where the target stood.
  // Where the motion goes: by default on the target's floor, facing as it did, in its camera's
  // view; in a calibrated camera the motion's own place.
  const std::string trajectory = a.get("--trajectory", camera ? "keep" : "fit");
  if (trajectory != "fit" && trajectory != "keep" && trajectory != "in-place")
    usageError("--trajectory: fit, keep or in-place", kTransferUsage);
  line += " trajectory=" + trajectory;
  if (!motionFile) line += " fixed-point=pelvis";  // a video's feet shake more than its pelvis
  if (camera && (motionFile || !motionCamera.empty()) && trajectory == "keep") line += " start-position=\"\"";
  // (A video's skeleton comes in the body model's own joints, poseestimate layout=smpl-24 above,
  // so that the retargeted bones are the model's and the fit follows them: BlazePose's 33
  // landmarks, converted to the model's joints only in the fit, leave it centimetres it cannot
  // reach.)
  line += " ! smplposegen target=" + inQuotes(target) + " ! smplrender name=render target=" + inQuotes(target);
  if (background != "plate") line += " background=" + inQuotes(background);
  if (a.flag("--fused-texture")) line += " appearance=fused";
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
  if (!width) {  // the main photo's size, as smplrender would take it
    const at::Camera& main = profile->views.at(profile->mainView).camera;  // the loader checked mainView
    width = main.width, height = main.height;
  }
  if ((format == "mp4" || format == "mkv") && width > 0 && (width % 2 || height % 2)) {
    // H.264 in I420 takes even sizes only; one row or column more (the camera is scaled to it).
    printWarning(std::to_string(width) + "x" + std::to_string(height) + " is odd, which H.264 cannot take: rendering " +
                 std::to_string(width + width % 2) + "x" + std::to_string(height + height % 2));
    width += width % 2, height += height % 2;
  }
  if (width) caps += ",width=" + std::to_string(width) + ",height=" + std::to_string(height);
  // The encoders take I420, which smplrender makes itself: only the body's box is converted
  // each frame, where a converter after it would convert the whole frame.
  const bool encoded = format == "mp4" || format == "mkv" || format == "webm";
  line += " ! " + caps + (encoded ? ",format=I420" : ",format=RGBA") + " ! queue max-size-buffers=4";
  const std::string sink = " ! filesink name=output location=" + inQuotes(output.writePath());
  if (format == "mp4" || format == "mkv")
    line += " ! " + x264Encoder() + " ! h264parse ! " + std::string(format == "mp4" ? "mp4mux" : "matroskamux") +
            " name=mux" + sink;
  else if (format == "webm")
    line += " ! vp8enc deadline=1 cpu-used=8 ! webmmux name=mux" + sink;
  else
    line += " ! pngenc ! multifilesink name=output location=" + inQuotes(output.writePath());

  GstElement* pipeline = launchPipeline(line);
  struct Unref {
    GstElement* p;
    ~Unref() { gst_object_unref(p); }
  } unref{pipeline};
  GstElement* render = gst_bin_get_by_name(GST_BIN(pipeline), "render");
  const std::unique_ptr<GstElement, void (*)(gpointer)> renderRef(render, gst_object_unref);
  GstPad* pad = gst_element_get_static_pad(render, "src");
  guint64 frames = 0;
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, countBuffer, &frames, nullptr);
  gst_object_unref(pad);
  const auto start = std::chrono::steady_clock::now();
  // Progress: frames so far, speed, and what is left by the source's position and duration.
  Progress progress;
  runPipeline(pipeline, {motion, out}, frames, [&] {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    gint64 position = -1, duration = -1;
    gst_element_query_position(render, GST_FORMAT_TIME, &position);
    gst_element_query_duration(pipeline, GST_FORMAT_TIME, &duration);
    char text[160];
    int n = std::snprintf(text, sizeof text, "%6llu frames  %5.1f fps", static_cast<unsigned long long>(frames),
                          seconds > 0 ? frames / seconds : 0);
    const double fraction = duration > 0 && position > 0 ? std::min(1.0, static_cast<double>(position) / duration) : -1;
    if (fraction >= 0)
      std::snprintf(text + n, sizeof text - n, "  %3.0f%%  %4.0f s left", 100 * fraction, seconds * (1 / fraction - 1));
    progress.update(text, fraction);
  });
  progress.finish();
  output.commit();
  std::printf("%s: %llu frames\n", out.c_str(), static_cast<unsigned long long>(frames));
  return 0;
}

const char* transferUsage() { return kTransferUsage; }
