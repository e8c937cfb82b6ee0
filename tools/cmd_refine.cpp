// actiontransfer refine: a motion made to agree with calibrated cameras' videos of the person
// who performed it. The motion (3D keypoints: a TRC, a BVH, a JSON skeleton) is put on the
// performer's own body (a profile from `actiontransfer target`) as the transfer does it, and each
// frame's pose is refined so the body's outline meets the person mask BlazePose finds in every
// given camera's frame (fit/silhouette_pose.h). Written as a smpl-24 JSON skeleton in the
// motion's world, which every command takes as a motion.
#include <gst/gst.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "body/model_file.h"
#include "bodyposestream.h"
#include "cli.h"
#include "common/error.h"
#include "common/text.h"
#include "fit/correction_smoother.h"
#include "fit/shape_fit.h"
#include "fit/silhouette_match.h"
#include "fit/silhouette_pose.h"
#include "motion/json_skeleton.h"
#include "perception/blazepose.h"
#include "pipeline_watch.h"
#include "skeleton/layout.h"
#include "target/calibration.h"
#include "target/target_profile.h"

namespace {

const char* kRefineUsage =
    "Usage: actiontransfer refine --motion FILE --performer DIR --calibration TOML --view CAM=VIDEO[,CAM=VIDEO...] -o OUT.json [OPTIONS]\n"
    "\n"
    "Makes a motion agree with calibrated videos of the person who performed it. The motion's 3D\n"
    "keypoints (in the calibration's world) are put on the performer's body as the transfer does\n"
    "(skelretarget trajectory=keep, smplposegen), and each frame's pose is refined so the body's\n"
    "outline meets the person BlazePose finds in each view's frame at that time (motion row i is\n"
    "video frame i). Keypoints put limbs a few centimetres off where cameras see them; the\n"
    "outline shows it. The root, trunk, head, hips, knees, shoulders and elbows move; ankles and\n"
    "feet stay where the keypoints stood them. Writes a smpl-24 JSON skeleton (world space, the\n"
    "motion's frame rate), which transfer, eval and motionparse take as a motion, and prints each\n"
    "view's mean silhouette IoU before and after.\n"
    "\n"
    "Options:\n"
    "  --motion FILE        TRC, BVH or JSON skeleton of the performer, in the calibration's world\n"
    "  --performer DIR      the performer's profile (actiontransfer target of the same person)\n"
    "  --calibration TOML   OpenCV/Pose2Sim calibration\n"
    "  --calibration-up AX  z (default; Pose2Sim's lab, turned Y-up as its TRC is) or y\n"
    "  --view CAM=VIDEO,... the calibration's cameras and their videos, frame-synchronous with the motion\n"
    "  --check CAM=VIDEO,.. cameras that judge and are not fitted: their IoU before and after is printed\n"
    "  --frames A-B         refine these frames only (0-based); the others are written as the keypoints put them\n"
    "  --smooth N           each frame's correction averaged with the N frames either side (Gaussian, default 4;\n"
    "                       0: none); the output lags N frames behind\n"
    "  -o, --output FILE    the refined motion (.json)\n"
    "  --model FILE         body model (default: $ACTIONTRANSFER_MODEL or the built one)\n"
    "\n"
    "Example (Pose2Sim: the motion refined by cam01 and cam02, to be judged in cam03):\n"
    "  actiontransfer refine --motion S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc --performer man.target \\\n"
    "      --calibration Calib_cams01-03.toml --view cam01=cam01.mp4,cam02=cam02.mp4 -o refined.json\n";

struct View {
  std::string name, video;
  at::Camera camera;
  std::unique_ptr<FramePuller> frames;
  std::unique_ptr<at::PoseTracker> tracker;
  bool judgeOnly = false;  // --check: measured, not fitted
  double iouBefore = 0, iouAfter = 0;
  int seen = 0;
};

}  // namespace

int cmdRefine(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2, {"--motion", "--performer", "--calibration", "--calibration-up", "--view", "--check", "--frames", "--smooth", "--model", "--output"}, {},
                           kRefineUsage);
  const std::string motion = a.get("--motion"), performer = a.get("--performer"), calibration = a.get("--calibration");
  const std::string model = a.get("--model", env("ACTIONTRANSFER_MODEL", AT_DEFAULT_MODEL)), up = a.get("--calibration-up", "z");
  if (motion.empty() || performer.empty() || calibration.empty() || !a.flag("--view"))
    usageError("refine needs --motion, --performer, --calibration and --view", kRefineUsage);
  if (a.outputs.size() != 1) usageError("refine needs one -o OUT.json", kRefineUsage);
  const std::string output = a.outputs[0];
  if (std::filesystem::path(output).extension() != ".json") usageError("-o: the refined motion is a .json skeleton", kRefineUsage);
  if (up != "y" && up != "z") usageError("--calibration-up: y or z", kRefineUsage);
  int first = 0, last = std::numeric_limits<int>::max();
  if (a.flag("--frames")) {
    const std::string f = a.get("--frames");
    if (std::sscanf(f.c_str(), "%d-%d", &first, &last) != 2 || first < 0 || last < first)
      usageError("--frames wants A-B with 0 <= A <= B", kRefineUsage);
  }
  int smoothRadius = 4;
  if (a.flag("--smooth")) {
    const std::string r = a.get("--smooth");
    char rest = 0;
    if (std::sscanf(r.c_str(), "%d%c", &smoothRadius, &rest) != 1 || smoothRadius < 0 || smoothRadius > 60)
      usageError("--smooth wants a number of frames from 0 to 60, not '" + r + "'", kRefineUsage);
  }
  for (const std::string& f : {motion, calibration})
    if (!std::filesystem::exists(f)) throw std::runtime_error(f + ": no such file");
  std::vector<std::string> inputs = filesInFolder(performer);
  inputs.insert(inputs.end(), {motion, calibration, model});
  for (const std::string& v : at::splitList(a.get("--view"))) inputs.push_back(v.substr(v.find('=') + 1));
  for (const std::string& v : at::splitList(a.get("--check"))) inputs.push_back(v.substr(v.find('=') + 1));
  OutputFile file(output, inputs);  // refused now if it cannot be written; .NAME.part until complete

  std::vector<at::CalibratedCamera> cameras = at::readCalibration(calibration);
  if (up == "z") at::calibrationToYUp(cameras);
  std::vector<View> views;
  for (const char* option : {"--view", "--check"}) {
    const std::string list = a.get(option);
    size_t start = 0;
    while (!list.empty() && start <= list.size()) {
      const size_t comma = std::min(list.find(',', start), list.size());
      const std::string item = list.substr(start, comma - start);
      const size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
        usageError(std::string(option) + " wants CAM=VIDEO items, not '" + item + "'", kRefineUsage);
      View v;
      v.name = item.substr(0, eq);
      v.video = item.substr(eq + 1);
      v.judgeOnly = std::string(option) == "--check";
      if (!std::filesystem::exists(v.video)) throw std::runtime_error(v.video + ": no such file");
      v.camera = at::calibratedCamera(cameras, v.name, calibration).camera;
      views.push_back(std::move(v));
      start = comma + 1;
    }
  }
  const at::TargetProfile profile = at::loadTargetProfile(performer);
  const at::BodyModel m = at::loadAnyBodyModel(model);
  const at::Vertices plain = at::shapedVertices(m, profile.shape);
  const at::JointPositions rest = at::regressJoints(m, plain);
  const at::Vertices shaped = at::withSurfaceOffsets(m, plain, profile.surfaceOffsets);

  at::PoseTrackerOptions to;
  to.mask = true;
  to.smoothing = false;
  const at::BlazePoseFiles files =
      at::BlazePoseFiles::in(env("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS), at::BlazePoseVariant::Full);
  for (View& v : views) {
    if (std::filesystem::is_regular_file(v.video) && std::filesystem::file_size(v.video) == 0)
      throw PipelineFailure(v.video + ": empty file");
    v.frames = std::make_unique<FramePuller>(decodedVideoLine(v.video), v.video);
    v.tracker = std::make_unique<at::PoseTracker>(files, to);
  }
  FramePuller poses("filesrc name=input location=" + inQuotes(motion) + " ! motionparse ! skelretarget target=" + inQuotes(performer) +
                        " trajectory=keep start-position=\"\" ! smplposegen target=" + inQuotes(performer) + " model=" + inQuotes(model),
                    motion);

  std::ofstream out(file.writePath());
  if (!out) throw PipelineFailure(output + ": cannot write");
  const at::JointLayout& smpl = at::jointLayout("smpl-24");
  std::optional<at::PoseCorrection> previous;
  const at::SilhouettePoseOptions options;
  // What a frame takes to the smoother and out again: its start, and its masks (at the comparison
  // size) to measure the written pose against.
  struct Pending {
    bool gap = false;
    at::BodyPose start = at::restPose();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
    std::vector<at::PreparedMask> masks;
    std::vector<View*> by;
    std::vector<double> before;  // each mask's IoU with the start
  };
  at::CorrectionSmoother<Pending> smoother(smoothRadius);
  Progress progress;
  int frame = 0, written = 0, refined = 0, carried = 0;
  const auto writeReady = [&](bool ended) {
    while (smoother.ready(ended)) {
      auto [correction, p] = smoother.pop();
      at::Skeleton s(smpl);
      if (!p.gap) {
        at::BodyPose pose = p.start;
        Eigen::Vector3d t = p.translation;
        if (correction) {
          for (int j = 0; j < at::kBodyJoints; ++j) pose[j] += correction->rotation[j];
          t += correction->translation;
        }
        const at::PosedSkeleton posed = at::forwardKinematics(m, rest, pose, t);
        if (!p.masks.empty()) {  // every view's IoU, with the pose as written
          const at::Vertices skinned = at::skin(m, shaped, rest, posed, pose);
          for (size_t k = 0; k < p.masks.size(); ++k) {
            p.by[k]->iouBefore += p.before[k];
            p.by[k]->iouAfter += at::silhouetteIou(at::bodySilhouette(m, skinned, p.masks[k].camera), p.masks[k].mask);
            ++p.by[k]->seen;
          }
        }
        for (int j = 0; j < at::kBodyJoints; ++j) s.position[j] = posed.joints[j], s.confidence[j] = 1;
      }
      out << at::jsonSequenceFrame(s, written == 0);
      ++written;
    }
  };
  bool more = true;
  while (more) {
    AtBodyPoseFrame pose;
    bool gap = false;
    double fps = 0;
    bool ok = true;
    more = poses.pullSample([&](GstSample* sample) {
      std::string name;
      int shapes = 0, fn = 0, fd = 1;
      if (!at_body_pose_format_from_caps(gst_sample_get_caps(sample), name, shapes, fn, fd)) ok = false;
      fps = fd ? static_cast<double>(fn) / fd : 0;
      GstBuffer* buffer = gst_sample_get_buffer(sample);
      gap = GST_BUFFER_FLAG_IS_SET(buffer, GST_BUFFER_FLAG_GAP);
      if (ok && !at_body_pose_from_buffer(buffer, shapes, pose)) ok = false;
    });
    if (!more) break;
    if (!ok) throw PipelineFailure(motion + ": the pose stream is not what smplposegen writes");
    if (frame == 0) out << at::jsonSequenceHeader(smpl, at::SkeletonSpace::World, fps > 0 ? fps : 30);
    std::vector<at::SilhouetteView> seen;
    Pending p;
    p.gap = gap;
    p.start = pose.rotations;
    p.translation = pose.translation;
    std::vector<View*> judgedBy;
    std::vector<at::PreparedMask> judged;
    for (View& v : views) {
      cv::Mat rgb;
      if (!v.frames->pull(rgb)) continue;  // this video has ended: the others go on
      if (frame == 0) v.camera.width = rgb.cols, v.camera.height = rgb.rows;  // the file's size, as eval does
      if (rgb.cols != v.camera.width || rgb.rows != v.camera.height) throw at::InputError(v.video, frame, "the video changes size");
      if (frame < first || frame > last) continue;
      const at::PoseLandmarks l = v.tracker->process(rgb, frame / (fps > 0 ? fps : 30));
      if (!l.found || gap) continue;
      const cv::Mat mask = l.mask > 0.5;
      if (v.judgeOnly) {
        judged.push_back(at::prepareMask(v.camera, mask, options.silhouetteHeight));
        judgedBy.push_back(&v);
      } else {
        seen.push_back({v.camera, mask});
        p.masks.push_back(at::prepareMask(v.camera, mask, options.silhouetteHeight));
        p.by.push_back(&v);
      }
    }
    std::optional<at::PoseCorrection> correction;
    if (!gap && !seen.empty()) {
      const at::SilhouettePoseFit f =
          at::refinePoseToSilhouettes(m, shaped, rest, p.start, p.translation, seen, previous ? &*previous : nullptr, options);
      p.before = f.viewIouBefore;
      if (f.kept || f.carried) correction = f.correction;
      previous = f.correction;
      refined += f.kept;
      carried += f.carried;
    }
    if (gap || seen.empty()) previous.reset();  // the temporal term does not reach across a gap
    if (!judged.empty() && !seen.empty()) {  // the cameras that judge: measured on the start here, on the pose as written later
      const at::Vertices before = at::skin(m, shaped, rest, at::forwardKinematics(m, rest, p.start, p.translation), p.start);
      for (size_t k = 0; k < judged.size(); ++k) {
        p.before.push_back(at::silhouetteIou(at::bodySilhouette(m, before, judged[k].camera), judged[k].mask));
        p.masks.push_back(std::move(judged[k]));
        p.by.push_back(judgedBy[k]);
      }
    }
    smoother.push(correction, std::move(p));
    writeReady(false);
    ++frame;
    progress.update(std::to_string(frame) + " frames refined", -1);
  }
  writeReady(true);
  progress.finish();
  if (!frame) throw at::InputError(motion, 0, "the motion gave no frames");
  out << at::jsonSequenceFooter();
  out.close();
  if (!out) throw PipelineFailure(output + ": cannot write");
  file.commit();
  std::printf("frames   %d  (%d refined, %d with the previous frame's correction; the others as the keypoints put them)\n", frame,
              refined, carried);
  for (const View& v : views)
    if (v.seen) std::printf("iou      %-8s %.4f -> %.4f  (silhouette against BlazePose's mask, %d frames%s)\n", v.name.c_str(),
                            v.iouBefore / v.seen, v.iouAfter / v.seen, v.seen, v.judgeOnly ? "; judged, not fitted" : "");
    else std::printf("iou      %-8s nobody found in %s\n", v.name.c_str(), v.video.c_str());
  std::printf("wrote    %s\n", output.c_str());
  return 0;
}

const char* refineUsage() { return kRefineUsage; }
