// actiontransfer eval: the paper's measures on real data (DESIGN.md "Quality"). Self-reenactment:
// a target built from some calibrated cameras, driven by the person's own 3D keypoints, rendered
// into another calibrated camera and compared with its real frames, frame by frame, with SSIM
// and PSNR over the whole frame and inside the person's box, against two baselines made from
// that camera's reference frame (frame 0): the frame itself, unchanged, and the frame warped
// piecewise-affinely by the projected keypoints. And the Brenner gradient of the target's texture.
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <cmath>
#include <limits>
#include <cstdio>
#include <fstream>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "body/model_file.h"
#include "cli.h"
#include "common/error.h"
#include "common/image_file.h"
#include "eval/image_metrics.h"
#include "motion/motion_stream.h"
#include "common/text.h"
#include "perception/blazepose.h"
#include "perception/person_matter.h"
#include "target/calibration.h"
#include "target/learned_inpaint.h"
#include "target/plate.h"
#include "target/target_profile.h"
#include "texture/uv_texture.h"

namespace {

const char* kEvalUsage =
    "Usage: actiontransfer eval --target DIR [--motion TRC|VIDEO --calibration TOML --camera NAME --video REAL.mp4] [OPTIONS]\n"
    "\n"
    "Measures a target profile. Always: the Brenner gradient (sharpness) of its texture. With a\n"
    "motion, a calibration, a camera and that camera's real video: self-reenactment, the target\n"
    "driven by the motion (kept where it is, no re-anchoring), rendered into the camera over its\n"
    "frame 0 without the person, compared with the real frames by SSIM and PSNR over the whole\n"
    "frame and inside the person's box (the projected keypoints, grown 15%), against two baselines\n"
    "from frame 0: the frame unchanged ('reference') and its person warped piecewise-affinely by\n"
    "the projected keypoints over the plate ('warp'); and the plate alone ('plate': the room as if\n"
    "nobody were there). The box is compared at its size and scaled to 256 and 512 px tall, as the\n"
    "papers compare. Motion row i is video frame i. Prints one line per measure and method, and the\n"
    "rendered body's silhouette IoU with the person BlazePose finds in each real frame (his mask, and\n"
    "his matte where rvm.pb is there). 'mask' is the avatar papers' protocol (ZJU-MoCap's): each image\n"
    "black outside its own person (the real one: BlazePose's mask; the render: its body; the\n"
    "baselines: frame 0's person, warped for 'warp'), compared in the box.\n"
    "\n"
    "The motion may also be a video filmed by that camera (usually --video itself): the person is\n"
    "then fitted from it as on the video path (poseestimate in the calibrated camera, its image\n"
    "joints in the fit unless --image-weight 0), and the box and the warp follow the person\n"
    "BlazePose finds in the real frames.\n"
    "\n"
    "Options:\n"
    "  --target DIR         the target profile (actiontransfer target)\n"
    "  --motion TRC|VIDEO   the person's own 3D keypoints, in the calibration's world; or a video\n"
    "  --image-weight W     with a video motion: smplposegen's image-weight (default 0.1)\n"
    "  --calibration TOML   OpenCV/Pose2Sim calibration\n"
    "  --calibration-up AX  z (default; Pose2Sim's lab, turned Y-up as its TRC is) or y\n"
    "  --camera NAME        the calibration's camera that filmed --video\n"
    "  --video FILE         the real video of that camera\n"
    "  --frames A-B         frames to compare (default 1 to the last)\n"
    "  --keypoints FILE     with a motion file: the keypoints the box and the warp follow, when the\n"
    "                       motion is another (a motion from 'refine', judged in the TRC's box)\n"
    "  --register-camera    with a motion file: first move the camera by the few pixels that lay\n"
    "                       the rendered frame-0 body best on the person there (silhouette IoU):\n"
    "                       how much of a gap is where the body lands, not what it looks like\n"
    "  --fused-texture      render the target's fused texture, not its views blended by direction\n"
    "  --no-learned-plate   the plate (frame 0 with the person's place filled) by Telea's inpainting,\n"
    "                       not by the learned completion the target step uses\n"
    "  --per-frame FILE     write a CSV line per compared frame: box SSIM and PSNR of the three,\n"
    "                       the silhouette IoU, how far the rendered body's centre of area lies\n"
    "                       from the real person's (px) and the ratio of their areas: where a\n"
    "                       figure drops, and whether the body is misplaced or misshapen\n"
    "  --save-frames DIR    write the rendered frames there (RGBA PNG, render_NNNN.png by frame), the\n"
    "                       plate, and compare_NNNN.jpg (real | render over the plate | warp)\n"
    "  --model FILE         body model (default: $ACTIONTRANSFER_MODEL or the built one)\n"
    "\n"
    "Example (Pose2Sim: appearance from cam01+cam02 frame 0, judged in cam03):\n"
    "  actiontransfer eval --target man.target --motion S00_P00_T01_BalancingTrial_0-100.trc \\\n"
    "      --calibration Calib_cams01-03.toml --camera cam03 --video cam03.mp4 --save-frames out/eval\n";




std::vector<cv::Point2f> project(const at::Camera& c, const at::Skeleton& s) {
  std::vector<cv::Point2f> out;
  for (int j = 0; j < s.size(); ++j) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    if (!s.valid(j)) {
      out.emplace_back(nan, nan);
      continue;
    }
    const Eigen::Vector2d p = c.project(s.position[j]);
    out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return out;
}

// BlazePose's image landmarks as keypoints (not visible enough: NaN, left out of boxes and warps).
std::vector<cv::Point2f> landmarkPoints(const at::PoseLandmarks& l) {
  std::vector<cv::Point2f> out;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int j = 0; j < at::kBlazePoseLandmarks; ++j)
    if (std::min(l.visibility[j], l.presence[j]) < 0.5) out.emplace_back(nan, nan);
    else out.emplace_back(static_cast<float>(l.image[j].x()), static_cast<float>(l.image[j].y()));
  return out;
}

// The render (straight alpha) over the plate.
cv::Mat over(const cv::Mat& rgba, const cv::Mat& rgb) {
  cv::Mat out = rgb.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const cv::Vec4b p = rgba.at<cv::Vec4b>(y, x);
      if (!p[3]) continue;
      cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) o[c] = static_cast<uchar>((p[c] * p[3] + o[c] * (255 - p[3]) + 127) / 255);
    }
  return out;
}

// The box compared again at the papers' fixed heights.
constexpr int kScaledHeights[2] = {256, 512};

struct Sums {
  double ssimFull = 0, psnrFull = 0, ssimBox = 0, psnrBox = 0, ssimMasked = 0, psnrMasked = 0;
  double ssimScaled[2] = {0, 0}, psnrScaled[2] = {0, 0};
  void addScaled(const at::FrameComparer* scaled, const cv::Rect& box, const cv::Mat& candidate) {
    for (int k = 0; k < 2; ++k) {
      const at::FrameScores s = scaled[k].compare(at::scaledBox(candidate, box, kScaledHeights[k]));
      ssimScaled[k] += s.ssim, psnrScaled[k] += s.psnr;
    }
  }
  // Adds one frame's scores; returns the box's, for the per-frame table.
  at::FrameScores add(const at::FrameComparer& full, const at::FrameComparer& box, const cv::Mat& candidate) {
    const at::FrameScores f = full.compare(candidate), b = box.compare(candidate);
    ssimFull += f.ssim, psnrFull += f.psnr, ssimBox += b.ssim, psnrBox += b.psnr;
    return b;
  }
  void addMasked(const at::FrameScores& m) { ssimMasked += m.ssim, psnrMasked += m.psnr; }
};

void textureMeasures(const std::string& target, const at::TargetProfile& p, const std::string& modelPath) {
  const cv::Mat bgr = at::readImageFile(target + "/" + p.texture, cv::IMREAD_COLOR);
  if (bgr.cols != bgr.rows) throw at::InputError(target + "/" + p.texture, 0, "the texture is not square");
  const at::BodyModel m = at::loadAnyBodyModel(modelPath);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  std::printf("brenner  texture  %.2f  (%zu views)\n", at::textureBrenner(rgb, at::buildUvTexelMap(m, rgb.cols)), p.views.size());
}

}  // namespace

int cmdEval(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2,
                           {"--target", "--motion", "--calibration", "--calibration-up", "--camera", "--video", "--frames",
                            "--save-frames", "--model", "--image-weight", "--per-frame", "--keypoints"},
                           {"--register-camera", "--fused-texture", "--no-learned-plate"}, kEvalUsage);
  const std::string target = a.get("--target"), motion = a.get("--motion"), calibration = a.get("--calibration");
  const std::string cameraName = a.get("--camera"), video = a.get("--video"), save = a.get("--save-frames");
  const std::string model = a.get("--model", env("ACTIONTRANSFER_MODEL", AT_DEFAULT_MODEL)), up = a.get("--calibration-up", "z");
  if (target.empty()) usageError("eval needs --target", kEvalUsage);
  if (up != "y" && up != "z") usageError("--calibration-up: y or z", kEvalUsage);
  const bool reenact = !motion.empty() || !calibration.empty() || !cameraName.empty() || !video.empty();
  if (reenact && (motion.empty() || calibration.empty() || cameraName.empty() || video.empty()))
    usageError("self-reenactment needs --motion, --calibration, --camera and --video together", kEvalUsage);
  int first = 1, last = -1;
  if (a.flag("--frames")) {
    const std::string f = a.get("--frames");
    if (std::sscanf(f.c_str(), "%d-%d", &first, &last) != 2 || first < 1 || last < first)
      usageError("--frames wants A-B with 1 <= A <= B (frame 0 is the reference)", kEvalUsage);
  }
  const at::TargetProfile profile = at::loadTargetProfile(target);
  textureMeasures(target, profile, model);
  if (!reenact) return 0;
  for (const std::string& f : {motion, video})
    if (!std::filesystem::exists(f)) throw std::runtime_error(f + ": no such file");

  // What eval reads, which nothing it writes may be.
  std::vector<std::string> inputs = filesInFolder(target);
  inputs.insert(inputs.end(), {motion, video, calibration, a.get("--keypoints"), model});
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> perFrame(nullptr, std::fclose);
  std::optional<OutputFile> perFrameFile;  // renamed into place when every frame is written
  if (a.flag("--per-frame")) {
    const std::string path = a.get("--per-frame");
    perFrameFile.emplace(path, inputs);
    perFrame.reset(std::fopen(perFrameFile->writePath().c_str(), "w"));
    if (!perFrame) throw PipelineFailure(path + ": cannot write");
    std::fprintf(perFrame.get(),
                 "frame,ssim_box_render,ssim_box_reference,ssim_box_warp,psnr_box_render,psnr_box_reference,psnr_box_warp,"
                 "iou,centre_dx,centre_dy,area_ratio\n");
  }
  if (!save.empty()) {  // an unwritable place fails now, not after the first frames
    std::error_code ec;
    refuseOutputOverInputs(save, inputs);
    std::filesystem::create_directories(save, ec);
    if (ec) throw PipelineFailure(save + ": cannot write here (" + ec.message() + ")");
  }
  std::vector<at::CalibratedCamera> cameras = at::readCalibration(calibration);
  if (up == "z") at::calibrationToYUp(cameras);
  at::Camera camera = at::calibratedCamera(cameras, cameraName, calibration).camera;
  // A motion file gives the person's keypoints; a video is fitted as the video path does it.
  const std::string ext = std::filesystem::path(motion).extension().string();
  const bool motionVideo = ext != ".bvh" && ext != ".trc" && ext != ".json";
  const std::string imageWeight = a.get("--image-weight");
  if (!imageWeight.empty()) {
    double w = 0;
    if (!motionVideo) usageError("--image-weight is for a video motion, not " + motion, kEvalUsage);
    if (!at::parseFiniteDouble(imageWeight, w) || w < 0 || w > 10) usageError("--image-weight: a number from 0 to 10", kEvalUsage);
  }
  std::optional<at::SkeletonSequence> keypoints;
  const std::string keypointFile = a.get("--keypoints");
  if (!keypointFile.empty() && motionVideo) usageError("--keypoints is for a motion file, not the video " + motion, kEvalUsage);
  if (!keypointFile.empty() && !std::filesystem::exists(keypointFile)) throw std::runtime_error(keypointFile + ": no such file");
  if (!motionVideo) keypoints = at::readMotionFile(keypointFile.empty() ? motion : keypointFile);

  // The real frames, and frame 0 as the reference.
  if (std::filesystem::is_regular_file(video) && std::filesystem::file_size(video) == 0) throw PipelineFailure(video + ": empty file");
  FramePuller real(decodedVideoLine(video), video);
  cv::Mat reference;
  if (!real.pull(reference)) throw PipelineFailure(video + ": no video frames (empty, truncated or damaged?)");
  // The calibration may say another width than the file (Pose2Sim's re-encoded cam01/02 are 8 px
  // narrower); the projection holds as it is, so the render takes the file's size and the K.
  camera.width = reference.cols;
  camera.height = reference.rows;
  const std::string extrinsics = cameraExtrinsics(camera);
  const int fps = keypoints ? std::max(1, static_cast<int>(std::lround(keypoints->fps))) : 0;
  // The target keeps the motion's own place (start-position empty: no re-anchoring).
  const std::string source = motionVideo ? " ! decodebin ! videoconvert ! poseestimate calibration=" + inQuotes(calibration) +
                                               " camera=" + inQuotes(cameraName) + " calibration-up=" + up
                                         : std::string(" ! motionparse");
  auto renderLine = [&](const at::Camera& c) {
    return "filesrc name=input location=" + inQuotes(motion) + source + " ! skelretarget target=" + inQuotes(target) +
           " trajectory=keep start-position=\"\" ! smplposegen target=" + inQuotes(target) +
           " image-weight=" + (imageWeight.empty() ? std::string("0.1") : imageWeight) + " ! smplrender model=" + inQuotes(model) +
           " target=" + inQuotes(target) + (a.flag("--fused-texture") ? " appearance=fused" : "") +
           " background=transparent intrinsics=" + cameraIntrinsics(c) + " extrinsics=" + extrinsics +
           " ! video/x-raw,format=RGBA,width=" + std::to_string(c.width) + ",height=" + std::to_string(c.height) +
           (fps ? ",framerate=" + std::to_string(fps) + "/1" : "");
  };
  auto rendered = std::make_unique<FramePuller>(renderLine(camera), motion);
  cv::Mat render0;
  if (!rendered->pull(render0)) throw at::InputError(motion, 0, "the motion gave no frames");

  // The plate: frame 0 without the person (BlazePose's mask, else the rendered body; grown).
  cv::Mat hole, person;
  std::unique_ptr<at::PoseTracker> tracker;  // also finds the person in every real frame (silhouette IoU)
  std::unique_ptr<at::PersonMatter> matter;  // the person's matte in them, when its model is there
  cv::extractChannel(render0, hole, 3);
  hole = hole > 0;
  person = hole.clone();
  std::vector<cv::Point2f> keypoints0;
  try {
    at::PoseTrackerOptions to;
    to.mask = true;
    to.smoothing = false;
    tracker = std::make_unique<at::PoseTracker>(
        at::BlazePoseFiles::in(env("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS), at::BlazePoseVariant::Full), to);
    const at::PoseLandmarks l = tracker->process(reference, 0.0);
    const std::string mattePath = at::PersonMatter::fileIn(env("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS));
    if (std::ifstream(mattePath).good()) matter = std::make_unique<at::PersonMatter>(mattePath);
    else std::fprintf(stderr, "actiontransfer: warning: %s: no matting model; the silhouettes are BlazePose's masks only\n", mattePath.c_str());
    if (l.found) {  // the real person only, so the plate (and the baselines) do not depend on the target
      // His matte where there is one: the plate's hole and the warp's cut-out follow his edge.
      person = (matter ? matter->matteStill(reference, l.region, l.mask) : l.mask) > 0.5;
      hole = person.clone();
      keypoints0 = landmarkPoints(l);
    }
  } catch (const std::exception& e) {
    if (motionVideo) throw;  // the box and the warp need the person in the real frames
    std::fprintf(stderr, "actiontransfer: warning: the plate uses the rendered body only (%s)\n", e.what());
  }
  if (motionVideo && keypoints0.empty()) throw at::InputError(video, 0, "nobody found in the reference frame");
  // On request the camera is registered on frame 0, the frame the baselines are made of: the
  // shift that lays the frame-0 body best on the person there moves the principal point, for the
  // render, the box and the warp alike. It tells how much of a gap is the body's place in this
  // camera (a calibration a few pixels off, a target whose two-view fit put its outline to one
  // side) rather than its shape or texture; one frame's pose error moves it too, so it is a
  // diagnosis, not the protocol. A video motion is fitted in the camera's own images.
  if (keypoints && !keypoints0.empty() && a.flag("--register-camera")) {
    cv::Mat body;
    cv::extractChannel(render0, body, 3);
    const at::MaskShift s = at::bestMaskShift(body > 127, person, std::max(8, camera.height / 32));
    std::printf("camera   %s registered on frame 0: the body moved %+d, %+d px (IoU %.3f -> %.3f there)\n", cameraName.c_str(),
                s.shift.x, s.shift.y, s.iouBefore, s.iouAfter);
    if (s.shift != cv::Point(0, 0)) {
      camera.K(0, 2) += s.shift.x;
      camera.K(1, 2) += s.shift.y;
      rendered = std::make_unique<FramePuller>(renderLine(camera), motion);
      if (!rendered->pull(render0)) throw at::InputError(motion, 0, "the motion gave no frames");
    }
  }
  cv::dilate(hole, hole, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(41, 41)));
  // The plate as the target step makes it: the learned completion where its network is.
  at::PlateFiller filler(a.flag("--no-learned-plate")
                             ? ""
                             : at::LearnedInpainter::fileIn(env("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS)));
  if (!filler.warning().empty()) std::fprintf(stderr, "actiontransfer: warning: %s\n", filler.warning().c_str());
  const cv::Mat plate = filler.fill(reference, hole);
  const std::string plateMethod = filler.method();
  if (!save.empty()) {
    cv::Mat bgr;
    cv::cvtColor(plate, bgr, cv::COLOR_RGB2BGR);
    writeImageFile(save + "/plate.png", bgr, inputs);
  }

  if (keypoints) keypoints0 = project(camera, keypoints->frames.at(0));
  const int motionFrames = keypoints ? static_cast<int>(keypoints->frames.size()) : std::numeric_limits<int>::max();
  Sums ours, copy, warp, empty;  // empty: the plate alone, the room without anybody
  int compared = 0, maskedFrames = 0;  // masked: the frames BlazePose found the man in (also the IoU's)
  double boxArea = 0, iouSum = 0, iouMatteSum = 0;
  int matted = 0;
  cv::Mat frame, render;
  Progress progress;
  for (int i = 1; real.pull(frame) && rendered->pull(render); ++i) {
    if (i < first) continue;
    if (last >= 0 && i > last) break;
    if (i >= motionFrames) break;
    if (render.size() != frame.size()) throw at::InputError(video, i, "the video changes size");
    // The real person (silhouette IoU; with a video motion, also the box and the warp's keypoints).
    at::PoseLandmarks seen;
    if (tracker) seen = tracker->process(frame, i / static_cast<double>(fps ? fps : 30));
    if (motionVideo && !seen.found) continue;  // no keypoints to compare by
    const std::vector<cv::Point2f> k = keypoints ? project(camera, keypoints->frames[i]) : landmarkPoints(seen);
    const cv::Rect box = at::boxAround(k, frame.size());
    if (box.width < 11 || box.height < 11) throw at::InputError(motion, i + 1, "the person is outside camera " + cameraName);
    const cv::Mat composed = over(render, plate);
    // The 2D baseline: the reference's person warped by the keypoints, over the same plate.
    cv::Mat warped = plate.clone();
    const cv::Mat warpedPerson = at::piecewiseAffineWarp(reference, keypoints0, k);
    const cv::Mat warpedMask = at::piecewiseAffineWarp(person, keypoints0, k);
    warpedPerson.copyTo(warped, warpedMask);
    const at::FrameComparer full(frame), inBox(frame, box);  // the real frame's statistics once for the three
    const at::FrameScores oursBox = ours.add(full, inBox, composed), copyBox = copy.add(full, inBox, reference),
                          warpBox = warp.add(full, inBox, warped);
    empty.add(full, inBox, plate);
    const at::FrameComparer scaled[2] = {at::FrameComparer(at::scaledBox(frame, box, kScaledHeights[0])),
                                         at::FrameComparer(at::scaledBox(frame, box, kScaledHeights[1]))};
    ours.addScaled(scaled, box, composed), copy.addScaled(scaled, box, reference), warp.addScaled(scaled, box, warped);
    empty.addScaled(scaled, box, plate);
    double iou = std::numeric_limits<double>::quiet_NaN();
    cv::Point2d centreOffset(iou, iou);
    double areaRatio = iou;
    boxArea += box.area();
    if (seen.found) {
      const cv::Mat realMask = seen.mask > 0.5;
      cv::Mat alpha;
      cv::extractChannel(render, alpha, 3);
      // The masked protocol: each person on black, against the real one on black.
      ours.addMasked(at::compareMasked(frame, realMask, over(render, cv::Mat::zeros(frame.size(), frame.type())),
                                       alpha > 0, box));
      copy.addMasked(at::compareMasked(frame, realMask, reference, person, box));
      warp.addMasked(at::compareMasked(frame, realMask, warpedPerson, warpedMask, box));
      ++maskedFrames;
      // How well the rendered body covers the real one: IoU with BlazePose's person mask.
      const cv::Mat body = alpha > 127;
      iou = static_cast<double>(cv::countNonZero(body & realMask)) / std::max(1, cv::countNonZero(body | realMask));
      iouSum += iou;
      if (matter) {  // ... and with his matte, its states carried from frame to frame
        const cv::Mat matte = matter->matte(frame, seen.region, seen.mask) > 0.5;
        iouMatteSum += static_cast<double>(cv::countNonZero(body & matte)) / std::max(1, cv::countNonZero(body | matte));
        ++matted;
      }
      const cv::Moments b = cv::moments(body, true), r = cv::moments(realMask, true);
      if (b.m00 > 0 && r.m00 > 0) centreOffset = {b.m10 / b.m00 - r.m10 / r.m00, b.m01 / b.m00 - r.m01 / r.m00};
      if (r.m00 > 0) areaRatio = b.m00 / r.m00;  // over 1: the body is drawn bigger than the man
    }
    if (!save.empty()) {
      char name[64];
      std::snprintf(name, sizeof name, "/render_%04d.png", i);
      cv::Mat bgra;
      cv::cvtColor(render, bgra, cv::COLOR_RGBA2BGRA);
      writeImageFile(save + name, bgra, inputs);
      // Real | render over the plate | warp baseline, the box drawn, at a quarter size: to look at.
      cv::Mat sheet;
      cv::hconcat(std::vector<cv::Mat>{frame, composed, warped}, sheet);
      for (int p = 0; p < 3; ++p) cv::rectangle(sheet, box + cv::Point(p * frame.cols, 0), cv::Scalar(255, 255, 0), 3);
      cv::resize(sheet, sheet, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
      cv::cvtColor(sheet, sheet, cv::COLOR_RGB2BGR);
      std::snprintf(name, sizeof name, "/compare_%04d.jpg", i);
      writeImageFile(save + name, sheet, inputs);
    }
    if (perFrame) {
      std::fprintf(perFrame.get(), "%d,%.4f,%.4f,%.4f,%.2f,%.2f,%.2f,%.4f,%.1f,%.1f,%.3f\n", i, oursBox.ssim, copyBox.ssim, warpBox.ssim,
                   oursBox.psnr, copyBox.psnr, warpBox.psnr, iou, centreOffset.x, centreOffset.y, areaRatio);
      std::fflush(perFrame.get());  // a long run can be watched
    }
    ++compared;
    const int total = keypoints ? std::min(last >= 0 ? last : motionFrames - 1, motionFrames - 1) - first + 1
                                : (last >= 0 ? last - first + 1 : -1);
    progress.update(std::to_string(compared) + " frames compared", total > 0 ? static_cast<double>(compared) / total : -1);
  }
  progress.finish();
  if (!compared) throw at::InputError(video, first, "no frames to compare");
  if (perFrame) {
    const bool written = std::fflush(perFrame.get()) == 0 && !std::ferror(perFrame.get());
    perFrame.reset();
    if (!written) throw PipelineFailure(a.get("--per-frame") + ": cannot write");
    perFrameFile->commit();
  }
  std::printf("frames   %d  (from %d, camera %s, %dx%d, box %.0f%% of the frame)\n", compared, first, cameraName.c_str(),
              frame.cols, frame.rows, 100.0 * boxArea / compared / (frame.cols * frame.rows));
  std::printf("plate    %s\n", plateMethod.c_str());
  const std::pair<const char*, const Sums*> methods[] = {{"render", &ours}, {"reference", &copy}, {"warp", &warp}, {"plate", &empty}};
  for (const auto& [name, s] : methods) std::printf("ssim     full  %-9s  %.4f\n", name, s->ssimFull / compared);
  for (const auto& [name, s] : methods) std::printf("psnr     full  %-9s  %.2f\n", name, s->psnrFull / compared);
  for (const auto& [name, s] : methods) std::printf("ssim     box   %-9s  %.4f\n", name, s->ssimBox / compared);
  for (const auto& [name, s] : methods) std::printf("psnr     box   %-9s  %.2f\n", name, s->psnrBox / compared);
  for (int k = 0; k < 2; ++k) {
    for (const auto& [name, s] : methods)
      std::printf("ssim     %dpx %-9s  %.4f  (the box scaled to %d px tall)\n", kScaledHeights[k], name, s->ssimScaled[k] / compared,
                  kScaledHeights[k]);
    for (const auto& [name, s] : methods) std::printf("psnr     %dpx %-9s  %.2f\n", kScaledHeights[k], name, s->psnrScaled[k] / compared);
  }
  if (maskedFrames) {
    for (const auto& [name, s] : methods)
      if (s != &empty)
        std::printf("ssim     mask  %-9s  %.4f  (black outside each person's mask, in the box; %d frames)\n", name,
                  s->ssimMasked / maskedFrames, maskedFrames);
    for (const auto& [name, s] : methods)
      if (s != &empty) std::printf("psnr     mask  %-9s  %.2f\n", name, s->psnrMasked / maskedFrames);
  }
  if (maskedFrames)
    std::printf("iou      body  render     %.4f  (silhouette against BlazePose's mask, %d frames)\n", iouSum / maskedFrames, maskedFrames);
  if (matted)
    std::printf("iou      matte render     %.4f  (silhouette against the person's matte, %d frames)\n", iouMatteSum / matted, matted);
  return 0;
}

const char* evalUsage() { return kEvalUsage; }
