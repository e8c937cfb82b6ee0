// Does a one-shot transfer from ordinary photos look right by default (on the floor, in view,
// facing as the target did)? Prints, for targets made from single uncalibrated photos (the
// Pose2Sim frames, the COCO skier) and a calibrated one:
//   - the floor found from the body against the calibration's (camera height, pitch, the angle
//     between the two floor normals in the camera);
//   - where the feet of the first rendered frame land against the photo's person (pixels, and as
//     a fraction of the person's height);
//   - over every CMU clip of the data and the Sports2D video as motions, with trajectory=fit: the
//     frames in which the whole body is inside the picture, and its largest height relative to
//     the first frame.
// With --steadiness, only how steady a video source is, measured as the world-frame trackers
// measure it (GVHMR, WHAM): each Pose2Sim camera on its own through poseestimate, with its
// calibration and with the default field of view, against the lab's keypoints (TRC, 60 fps):
//   - pelvis error, median and 90th percentile, and the median after removing one constant
//     offset (the median of the differences); without calibration after one rigid alignment of
//     the whole clip (its world's origin and heading are arbitrary);
//   - acceleration of the pelvis (mm/frame^2): the 95th percentile against the lab's, and the
//     error (mean and 95th percentile of the difference from the lab's);
//   - foot sliding: how far the ankle moves (mm/frame) while the lab's ankle is planted (moves
//     under 3 mm/frame), the lab's own figure beside it;
//   - the other side of it: of the ankle-frames poseestimate held (its AtFootContactsMeta), the
//     share where the lab's ankle moved, and how fast (a foot held that should have moved);
//   - the pelvis's path length against the lab's;
//   - the same motion retargeted onto the COCO skier as transfer runs it, and the body the output
//     shows (smplposegen's posed model, which smplrender draws): in the world, and projected
//     through the render camera (pixels of the pelvis's acceleration and of the ankles' steps
//     while the lab's are planted).
// With --steadiness --rate N, the same with the videos dropped to N frames/s before poseestimate
// (as a 30 fps video of the same scene would come) and the lab's keypoints sampled alike: the
// per-frame figures are then per N-th of a second, the lab's beside them. --rgb: the videos
// converted to RGB before poseestimate, as before it read the decoder's I420 itself.
// Usage: trajectory_bench [--quick | --steadiness [--rate N] [--rgb]]   (data: $ACTIONTRANSFER_DATA; models as the CLI finds them)
#include "bench_main.h"

#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <Eigen/Geometry>

#include "body/model_file.h"
#include "fit/pose_prior.h"
#include "perception/blazepose.h"
#include "plugin.h"
#include "common/camera.h"
#include "target/calibration.h"
#include "target/target_builder.h"
#include "target/target_profile.h"
#include "motion/motion_stream.h"
#include "skeleton/layout.h"
#include "footcontactsmeta.h"

namespace {

namespace fs = std::filesystem;

// The frames of a launch line ending in RGBA video (or the raw bytes of other buffers); `held`:
// each buffer's feet said planted (AtFootContactsMeta; none: not planted).
std::vector<cv::Mat> pullFrames(const std::string& line, bool video = true, std::vector<std::array<bool, 2>>* held = nullptr) {
  std::vector<cv::Mat> frames;
  GError* err = nullptr;
  GstElement* p = gst_parse_launch((line + " ! appsink name=sink sync=false").c_str(), &err);
  if (!p) throw std::runtime_error(err ? err->message : "bad pipeline");
  GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  gst_element_set_state(p, GST_STATE_PLAYING);
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    GstMapInfo map;
    GstBuffer* b = gst_sample_get_buffer(s);
    gst_buffer_map(b, &map, GST_MAP_READ);
    if (video) {
      GstVideoInfo info;
      gst_video_info_from_caps(&info, gst_sample_get_caps(s));
      cv::Mat(GST_VIDEO_INFO_HEIGHT(&info), GST_VIDEO_INFO_WIDTH(&info), CV_8UC4, map.data, GST_VIDEO_INFO_PLANE_STRIDE(&info, 0))
          .copyTo(frames.emplace_back());
    } else {
      cv::Mat(1, static_cast<int>(map.size / sizeof(float)), CV_32F, map.data).copyTo(frames.emplace_back());
    }
    if (held) {
      const AtFootContactsMeta* c = at_buffer_get_foot_contacts_meta(b);
      held->push_back({c && c->planted[0], c && c->planted[1]});
    }
    gst_buffer_unmap(b, &map);
    gst_sample_unref(s);
  }
  GstBus* bus = gst_element_get_bus(p);
  if (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    std::fprintf(stderr, "  pipeline error: %s\n", e->message);
    g_error_free(e);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(p);
  return frames;
}

cv::Mat alphaMask(const cv::Mat& rgba) {
  cv::Mat alpha;
  cv::extractChannel(rgba, alpha, 3);
  return alpha > 127;
}

// Between the ankles BlazePose finds (landmarks 27, 28), and the person's height (mask box).
std::optional<cv::Point2d> anklesOf(at::PoseTracker& tracker, const cv::Mat& rgb, double* height) {
  tracker.reset();
  const at::PoseLandmarks l = tracker.process(rgb, 0);
  if (!l.found) return std::nullopt;
  if (height) *height = cv::boundingRect(l.mask > 0.5).height;
  return cv::Point2d(0.5 * (l.image[27].x() + l.image[28].x()), 0.5 * (l.image[27].y() + l.image[28].y()));
}

// --rate: the videos' frames dropped to a rate before poseestimate, and the lab's sampled alike.
struct SourceRate {
  int step = 1;                   // lab frames per source frame
  std::string decode = " ! decodebin";  // what comes before videoconvert ! poseestimate
  double planted = 0.003;         // a lab ankle moving less than this in a frame is planted, m
  std::string format;             // --rgb: the frames converted to RGB before poseestimate (else it reads the decoder's I420)
} gRate;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()))];
}

// One camera's world skeletons against the lab's, frame by frame (frames without a person out).
struct SteadinessFigures {
  int frames = 0;
  double pelvisMedian = NAN, pelvisP90 = NAN, offsetRemovedMedian = NAN;
  double accelP95 = NAN, truthAccelP95 = NAN, accelErrorMean = NAN, accelErrorP95 = NAN;
  double sliding = NAN, slidingP90 = NAN, truthSliding = NAN;
  // Of the ankle-frames the source held (said planted), the share where the lab's ankle moved
  // (3 mm/frame or more), and how fast it moved there: a foot held that should not be.
  double heldMoving = NAN, heldMovingStep = NAN;
  double path = NAN, truthPath = NAN;
  // Calibrated: that offset (median of the differences) in the camera's terms, cm: along the ray
  // to the lab's pelvis (> 0: further), up (> 0: higher), across (> 0: to the camera's right);
  // and the median of the pelvis's difference in the picture, pixels.
  double offsetAlong = NAN, offsetUp = NAN, offsetAcross = NAN, pixelMedian = NAN;
  // The path's length in the same terms (sums of each frame's step along the ray, up, across), m.
  double pathAlong = 0, pathUp = 0, pathAcross = 0, truePathAlong = 0, truePathUp = 0, truePathAcross = 0;
};

constexpr int kLeftHip = 23, kRightHip = 24, kLeftAnkle = 27, kRightAnkle = 28;

// Where a layout's pelvis (the midpoint of two joints, or one joint twice) and ankles are.
struct BodyJoints {
  int hips[2], ankles[2];
};
constexpr BodyJoints kBlazePose33{{kLeftHip, kRightHip}, {kLeftAnkle, kRightAnkle}};
constexpr BodyJoints kSmpl24{{0, 0}, {7, 8}};

SteadinessFigures steadiness(const std::vector<cv::Mat>& ours, const at::SkeletonSequence& lab, bool align,
                             const BodyJoints& j = kBlazePose33, const std::vector<std::array<bool, 2>>& held = {},
                             const at::Camera* camera = nullptr) {
  const auto joint = [](const cv::Mat& f, int j) {
    return Eigen::Vector3d(f.at<float>(0, 4 * j), f.at<float>(0, 4 * j + 1), f.at<float>(0, 4 * j + 2));
  };
  // Per frame: the pelvis and ankles, ours and the lab's (nothing where ours has no person).
  struct Sample {
    bool seen = false;
    Eigen::Vector3d pelvis, ankles[2], truePelvis, trueAnkles[2];
  };
  std::vector<Sample> s(std::min(ours.size(), lab.frames.size()));
  for (std::size_t i = 0; i < s.size(); ++i) {
    const cv::Mat& f = ours[i];
    const at::Skeleton& l = lab.frames[i];
    s[i].truePelvis = (l.position[kLeftHip] + l.position[kRightHip]) / 2;
    s[i].trueAnkles[0] = l.position[kLeftAnkle], s[i].trueAnkles[1] = l.position[kRightAnkle];
    const int needed = 4 * (std::max({j.hips[0], j.hips[1], j.ankles[0], j.ankles[1]}) + 1);
    if (f.cols < needed || f.at<float>(0, 4 * j.hips[0] + 3) <= 0 || f.at<float>(0, 4 * j.hips[1] + 3) <= 0) continue;
    s[i].seen = true;
    s[i].pelvis = (joint(f, j.hips[0]) + joint(f, j.hips[1])) / 2;
    s[i].ankles[0] = joint(f, j.ankles[0]), s[i].ankles[1] = joint(f, j.ankles[1]);
  }
  SteadinessFigures out;
  if (align) {  // one rigid motion of the whole clip onto the lab's
    std::vector<int> seen;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (s[i].seen) seen.push_back(static_cast<int>(i));
    if (seen.size() < 3) return out;
    Eigen::Matrix3Xd a(3, seen.size()), b(3, seen.size());
    for (std::size_t k = 0; k < seen.size(); ++k) a.col(k) = s[seen[k]].pelvis, b.col(k) = s[seen[k]].truePelvis;
    const Eigen::Matrix4d m = Eigen::umeyama(a, b, false);
    const auto move = [&](Eigen::Vector3d& p) { p = (m * p.homogeneous()).head<3>(); };
    for (Sample& x : s)
      if (x.seen) move(x.pelvis), move(x.ankles[0]), move(x.ankles[1]);
  }
  std::vector<double> errors, dx, dy, dz;
  for (const Sample& x : s)
    if (x.seen) {
      const Eigen::Vector3d d = x.pelvis - x.truePelvis;
      errors.push_back(d.norm());
      dx.push_back(d.x()), dy.push_back(d.y()), dz.push_back(d.z());
      ++out.frames;
    }
  if (errors.empty()) return out;
  out.pelvisMedian = percentile(errors, 0.5), out.pelvisP90 = percentile(errors, 0.9);
  const Eigen::Vector3d offset(percentile(dx, 0.5), percentile(dy, 0.5), percentile(dz, 0.5));
  std::vector<double> residual;
  for (const Sample& x : s)
    if (x.seen) residual.push_back((x.pelvis - offset - x.truePelvis).norm());
  out.offsetRemovedMedian = percentile(residual, 0.5);
  if (camera) {
    // A vector near the lab's pelvis `at`, in the camera's terms: along the ray to it, up, across.
    const auto terms = [&](const Eigen::Vector3d& d, const Eigen::Vector3d& at) {
      const Eigen::Vector3d ray = (at - camera->centre()).normalized();
      return Eigen::Vector3d(d.dot(ray), d.y(), d.dot(ray.cross(Eigen::Vector3d::UnitY()).normalized()));
    };
    std::vector<double> along, up, across, pixels;
    for (const Sample& x : s) {
      if (!x.seen) continue;
      const Eigen::Vector3d d = 100 * terms(x.pelvis - x.truePelvis, x.truePelvis);
      along.push_back(d.x()), up.push_back(d.y()), across.push_back(d.z());
      pixels.push_back((camera->project(x.pelvis) - camera->project(x.truePelvis)).norm());
    }
    out.offsetAlong = percentile(along, 0.5), out.offsetUp = percentile(up, 0.5), out.offsetAcross = percentile(across, 0.5);
    out.pixelMedian = percentile(pixels, 0.5);
    // The path split the same way (each frame's step, the lab's ray at that frame).
    Eigen::Vector3d path = Eigen::Vector3d::Zero(), truePath = Eigen::Vector3d::Zero();
    for (std::size_t i = 1; i < s.size(); ++i) {
      if (!s[i].seen || !s[i - 1].seen) continue;
      path += terms(s[i].pelvis - s[i - 1].pelvis, s[i].truePelvis).cwiseAbs();
      truePath += terms(s[i].truePelvis - s[i - 1].truePelvis, s[i].truePelvis).cwiseAbs();
    }
    out.pathAlong = path.x(), out.pathUp = path.y(), out.pathAcross = path.z();
    out.truePathAlong = truePath.x(), out.truePathUp = truePath.y(), out.truePathAcross = truePath.z();
  }
  // Differences over consecutive seen frames only.
  std::vector<double> accel, truthAccel, accelError, slide, truthSlide;
  double path = 0, truthPath = 0;
  int heldFrames = 0, heldMoving = 0;
  double heldMovingSum = 0;
  for (std::size_t i = 1; i < s.size(); ++i) {
    if (!s[i].seen || !s[i - 1].seen) continue;
    for (int side = 0; i < held.size() && side < 2; ++side) {
      if (!held[i][side]) continue;
      const double truthStep = (s[i].trueAnkles[side] - s[i - 1].trueAnkles[side]).norm();
      ++heldFrames;
      if (truthStep >= gRate.planted) ++heldMoving, heldMovingSum += 1000 * truthStep;
    }
    path += (s[i].pelvis - s[i - 1].pelvis).norm();
    truthPath += (s[i].truePelvis - s[i - 1].truePelvis).norm();
    for (int side = 0; side < 2; ++side) {
      const double truthStep = (s[i].trueAnkles[side] - s[i - 1].trueAnkles[side]).norm();
      if (truthStep >= gRate.planted) continue;  // the lab's foot is not planted
      slide.push_back(1000 * (s[i].ankles[side] - s[i - 1].ankles[side]).norm());
      truthSlide.push_back(1000 * truthStep);
    }
    if (i + 1 >= s.size() || !s[i + 1].seen) continue;
    const Eigen::Vector3d a = s[i + 1].pelvis - 2 * s[i].pelvis + s[i - 1].pelvis;
    const Eigen::Vector3d t = s[i + 1].truePelvis - 2 * s[i].truePelvis + s[i - 1].truePelvis;
    accel.push_back(1000 * a.norm()), truthAccel.push_back(1000 * t.norm()), accelError.push_back(1000 * (a - t).norm());
  }
  out.accelP95 = percentile(accel, 0.95), out.truthAccelP95 = percentile(truthAccel, 0.95);
  double sum = 0;
  for (double e : accelError) sum += e;
  out.accelErrorMean = accelError.empty() ? NAN : sum / accelError.size();
  out.accelErrorP95 = percentile(accelError, 0.95);
  sum = 0;
  for (double e : slide) sum += e;
  out.sliding = slide.empty() ? NAN : sum / slide.size();
  out.slidingP90 = percentile(slide, 0.9);
  sum = 0;
  for (double e : truthSlide) sum += e;
  out.truthSliding = truthSlide.empty() ? NAN : sum / truthSlide.size();
  out.path = path, out.truthPath = truthPath;
  if (heldFrames > 0) out.heldMoving = static_cast<double>(heldMoving) / heldFrames;
  if (heldMoving > 0) out.heldMovingStep = heldMovingSum / heldMoving;
  return out;
}

// BlazePose's own hips in the picture against the lab's pelvis projected (median pixels), and the
// median error of a pelvis on the ray through those hips at the best depth, m: the part of the
// miss no depth can remove (the two keypoint sets disagree in the image itself).
struct HipsInPicture {
  double miss = NAN, bestOnRay = NAN;
};

HipsInPicture blazePoseHips(const std::string& video, const at::SkeletonSequence& lab, const at::Camera& c) {
  const std::vector<cv::Mat> image = pullFrames("filesrc location=" + video + gRate.decode + " ! videoconvert" + gRate.format + " ! poseestimate ! "
                                                "application/x-skeleton,layout=blazepose-33,space=image", false);
  std::vector<double> miss, bound;
  const Eigen::Matrix3d toRay = c.R.transpose() * c.K.inverse();
  for (std::size_t i = 0; i < std::min(image.size(), lab.frames.size()); ++i) {
    const cv::Mat& m = image[i];
    if (m.cols < 4 * (kRightHip + 1) || m.at<float>(0, 4 * kLeftHip + 3) <= 0 || m.at<float>(0, 4 * kRightHip + 3) <= 0) continue;
    const Eigen::Vector2d ours(0.5 * (m.at<float>(0, 4 * kLeftHip) + m.at<float>(0, 4 * kRightHip)),
                               0.5 * (m.at<float>(0, 4 * kLeftHip + 1) + m.at<float>(0, 4 * kRightHip + 1)));
    const Eigen::Vector3d truth = (lab.frames[i].position[kLeftHip] + lab.frames[i].position[kRightHip]) / 2;
    miss.push_back((ours - c.project(truth)).norm());
    const Eigen::Vector3d ray = (toRay * ours.homogeneous()).normalized();
    const Eigen::Vector3d v = truth - c.centre();
    bound.push_back((v - std::max(0.0, v.dot(ray)) * ray).norm());
  }
  return {percentile(miss, 0.5), percentile(bound, 0.5)};
}

int steadinessMain(const std::string& data, const at::BodyModel& model, const at::TargetBuildOptions& options) {
  const std::string p2s = data + "/multiview/pose2sim_single";
  const std::string calibration = p2s + "/calibration/Calib_cams01-03.toml";
  at::MotionReadOptions o;
  o.layout = &at::jointLayout("blazepose-33");
  o.restFrame = at::RestFrame::Keep;
  at::SkeletonSequence lab = at::readMotionFile(p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc", o);
  if (gRate.step > 1) {
    std::vector<at::Skeleton> kept;
    for (std::size_t i = 0; i < lab.frames.size(); i += gRate.step) kept.push_back(lab.frames[i]);
    lab.frames = kept;
  }
  std::printf("steadiness of a video source: Pose2Sim, each camera on its own, %zu frames at %d fps, against the lab's "
              "keypoints\n", lab.frames.size(), 60 / gRate.step);
  std::printf("  %-5s %-12s %6s | %21s %8s | %15s %17s | %17s %9s | %20s | %15s\n", "cam", "camera", "frames", "pelvis cm: med p90",
              "-offset", "accel p95 / lab", "accel error mean", "sliding mean p90", "lab", "held, lab's moving", "path m / lab");
  double worst[4] = {0, 0, 0, 0};  // calibrated: pelvis median, accel ratio, sliding, path error
  std::vector<at::CalibratedCamera> cameras = at::readCalibration(calibration);
  at::calibrationToYUp(cameras);
  std::vector<std::string> offsets;  // the calibrated rows' offsets, printed after the table
  // Each camera calibrated and with the default field of view, and calibrated without the lag
  // (trajectory-lag=0, as live runs it): the lag's share in the same run.
  struct Row {
    bool calibrated, causal;
  };
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    const at::Camera& camera = at::calibratedCamera(cameras, cam, calibration).camera;
    HipsInPicture hips;  // per camera: BlazePose's image hips, whatever the lag
    for (const Row row : {Row{true, false}, Row{false, false}, Row{true, true}}) {
      const bool calibrated = row.calibrated;
      const std::string line = "filesrc location=" + p2s + "/videos/" + cam + ".mp4" + gRate.decode + " ! videoconvert" + gRate.format + " ! poseestimate " +
                               (calibrated ? "calibration=" + calibration + " camera=" + cam : std::string()) +
                               (row.causal ? " trajectory-lag=0" : "") + " ! application/x-skeleton,layout=blazepose-33,space=world";
      std::vector<std::array<bool, 2>> held;
      const std::vector<cv::Mat> frames = pullFrames(line, false, &held);
      const SteadinessFigures f = steadiness(frames, lab, !calibrated, kBlazePose33, held,
                                             calibrated ? &camera : nullptr);
      if (calibrated) {
        if (std::isnan(hips.miss)) hips = blazePoseHips(p2s + "/videos/" + cam + ".mp4", lab, camera);
        char text[300];
        std::snprintf(text, sizeof text, "  %-5s %-12s | %6.1f %6.1f %7.1f | %7.1f %9.1f %9.1f | %4.2f / %4.2f %4.2f / %4.2f %4.2f / %4.2f\n",
                      cam, row.causal ? "calib, lag 0" : "calibrated", f.offsetAlong, f.offsetUp, f.offsetAcross, f.pixelMedian,
                      hips.miss, 100 * hips.bestOnRay, f.pathAlong, f.truePathAlong, f.pathUp, f.truePathUp, f.pathAcross, f.truePathAcross);
        offsets.push_back(text);
      }
      std::printf("  %-5s %-12s %6d | %10.1f %10.1f %8.1f | %7.1f / %5.1f %8.1f %8.1f | %8.1f %8.1f %9.1f | %4.0f%% %6.1f mm/frame | "
                  "%6.2f / %6.2f\n", cam,
                  row.causal ? "calib, lag 0" : calibrated ? "calibrated" : "default fov", f.frames, 100 * f.pelvisMedian, 100 * f.pelvisP90,
                  100 * f.offsetRemovedMedian, f.accelP95, f.truthAccelP95, f.accelErrorMean, f.accelErrorP95, f.sliding,
                  f.slidingP90, f.truthSliding, 100 * f.heldMoving, f.heldMovingStep, f.path, f.truthPath);
      if (!calibrated || row.causal) continue;
      worst[0] = std::max(worst[0], 100 * f.pelvisMedian);
      worst[1] = std::max(worst[1], f.accelP95 / f.truthAccelP95);
      worst[2] = std::max(worst[2], f.sliding);
      worst[3] = std::max(worst[3], std::abs(f.path / f.truthPath - 1));
    }
  }
  std::printf("calibrated, where the pelvis's error lies: the offset (median difference, cm) along the camera's ray to the lab's\n"
              "pelvis, up and across; the median miss in the picture (px) of ours and of BlazePose's own image hips, and the median\n"
              "error (cm) of a pelvis on the ray through those hips at the best depth (what no depth can remove); the path (m) along\n"
              "the ray, up and across, ours / the lab's\n"
              "  %-5s %-12s | %6s %6s %7s | %7s %9s %9s | %11s %11s %11s\n", "cam", "camera", "along", "up", "across", "px ours",
              "BlazePose", "best, cm", "path along", "up", "across");
  for (const std::string& o : offsets) std::printf("%s", o.c_str());
  std::printf("calibrated, worst camera: pelvis median %.1f cm (goal < 8), acceleration p95 %.2fx the lab's (goal <= 1.5), "
              "sliding %.1f mm/frame (goal < 5), path %.0f%% off (goal within 15%%)\n",
              worst[0], worst[1], worst[2], 100 * worst[3]);

  // The whole chain: the same motion retargeted onto another person (the COCO skier, shorter
  // legs), as transfer runs it (poseestimate layout=smpl-24 ! skelretarget fixed-point=pelvis, in
  // the source's place as with --camera, trajectory=keep, or on the target's floor and in its view
  // by default, trajectory=fit; then smplposegen image-weight=0): the skeleton, and the body the
  // output shows (smplposegen's posed model, which smplrender draws, its joints also projected
  // through the render camera: the target photo's). The last row per camera is the elements'
  // defaults (BlazePose's 33 landmarks, the image joints in the fit), for comparison. In fit the
  // world is the target's, the path scaled by the legs' ratio.
  const std::string work = (fs::temp_directory_path() / "trajectory_bench").string();
  fs::create_directories(work);
  const std::string target = work + "/skier.target";
  at::writeTarget(at::buildTarget(model, {{data + "/images/coco_skier/000000000785.jpg", std::nullopt}}, options), target);
  const at::TargetProfile profile = at::loadTargetProfile(target);
  const at::Camera& view = profile.views[profile.mainView].camera;
  std::printf("\nretargeted onto the skier, calibrated: the skeleton, and the rendered body (smplposegen's posed model) in the "
              "world and in the %dx%d output\n", view.width, view.height);
  std::printf("  %-5s %-15s | %15s %17s | %15s %17s %15s | %8s %9s\n", "cam", "chain", "skel accel p95", "skel sliding p90",
              "body accel p95", "body sliding p90", "body path / lab", "px: acc", "px: slide");
  struct Chain {
    const char* name;
    std::string source, trajectory, fit;
  };
  const Chain chains[] = {{"transfer, keep", " layout=smpl-24", "keep", " image-weight=0"},
                          {"transfer, fit", " layout=smpl-24", "fit", " image-weight=0"},
                          {"defaults, keep", "", "keep", ""}};
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    for (const Chain& chain : chains) {
      const std::string retargeted = "filesrc location=" + p2s + "/videos/" + cam + ".mp4" + gRate.decode + " ! videoconvert ! poseestimate" +
                                     chain.source + " calibration=" + calibration + " camera=" + cam + " ! skelretarget target=" +
                                     target + " trajectory=" + chain.trajectory + " fixed-point=pelvis";
      // In the layout the fit gets.
      const bool ownJoints = !chain.source.empty();
      const SteadinessFigures skeleton =
          steadiness(pullFrames(retargeted + " ! application/x-skeleton,layout=" + (ownJoints ? "smpl-24" : "blazepose-33"), false), lab,
                     false, ownJoints ? kSmpl24 : kBlazePose33);
      // The stream's posed joints (its last 24 x 3 floats) as a skeleton frame (x, y, z, confidence).
      std::vector<cv::Mat> bodies;
      for (const cv::Mat& b : pullFrames(retargeted + " ! smplposegen target=" + target + chain.fit + " ! application/x-body-pose", false)) {
        if (b.cols < 24 * 3) continue;
        cv::Mat& f = bodies.emplace_back(1, 24 * 4, CV_32F);
        for (int j = 0; j < 24; ++j) {
          for (int k = 0; k < 3; ++k) f.at<float>(0, 4 * j + k) = b.at<float>(0, b.cols - 72 + 3 * j + k);
          f.at<float>(0, 4 * j + 3) = 1;
        }
      }
      const SteadinessFigures body = steadiness(bodies, lab, false, kSmpl24);
      // In the picture: the pelvis's acceleration (95th percentile) and the ankles' steps while
      // the lab's are planted, pixels.
      const auto pixel = [&](const cv::Mat& b, int j) {
        return view.project(Eigen::Vector3d(b.at<float>(0, 4 * j), b.at<float>(0, 4 * j + 1), b.at<float>(0, 4 * j + 2)));
      };
      std::vector<double> accel, slide;
      for (std::size_t i = 1; i < bodies.size() && i < lab.frames.size(); ++i) {
        for (int side = 0; side < 2; ++side) {
          const int a = kSmpl24.ankles[side], l = side ? kRightAnkle : kLeftAnkle;
          if ((lab.frames[i].position[l] - lab.frames[i - 1].position[l]).norm() < gRate.planted)
            slide.push_back((pixel(bodies[i], a) - pixel(bodies[i - 1], a)).norm());
        }
        if (i + 1 < bodies.size())
          accel.push_back((pixel(bodies[i + 1], 0) - 2 * pixel(bodies[i], 0) + pixel(bodies[i - 1], 0)).norm());
      }
      double slideMean = 0;
      for (double x : slide) slideMean += x / slide.size();
      std::printf("  %-5s %-15s | %6.1f / %5.1f %8.1f %8.1f | %6.1f / %5.1f %8.1f %8.1f %6.2f / %6.2f | %8.2f %9.2f\n", cam, chain.name,
                  skeleton.accelP95, skeleton.truthAccelP95, skeleton.sliding, skeleton.slidingP90, body.accelP95, body.truthAccelP95,
                  body.sliding, body.slidingP90, body.path, body.truthPath, percentile(accel, 0.95), slideMean);
    }
  }
  return 0;
}

struct Target {
  std::string name, dir, photo;
  bool calibrated = false;
};

}  // namespace

int benchMain(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  const bool quick = argc > 1 && !std::strcmp(argv[1], "--quick");
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  const std::string data = benchEnv("ACTIONTRANSFER_DATA", AT_DEFAULT_DATA);
  const std::string p2s = data + "/multiview/pose2sim_single";
  const std::string work = (fs::temp_directory_path() / "trajectory_bench").string();
  fs::create_directories(work);

  const at::BodyModel model = at::loadAnyBodyModel(benchEnv("ACTIONTRANSFER_MODEL", AT_DEFAULT_MODEL));
  const at::PosePrior prior = at::loadPosePrior(benchEnv("ACTIONTRANSFER_PRIOR", AT_DEFAULT_PRIOR));
  at::TargetBuildOptions o;
  o.poseModelDir = benchEnv("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS);
  o.prior = &prior;
  o.atlasSize = 128;
  if (argc > 1 && !std::strcmp(argv[1], "--steadiness")) {
    for (int i = 2; i < argc; ++i)
      if (!std::strcmp(argv[i], "--rgb")) gRate.format = " ! video/x-raw,format=RGB";
    if (argc > 3 && !std::strcmp(argv[2], "--rate")) {
      const int rate = std::atoi(argv[3]);
      if (rate < 1 || rate > 60 || 60 % rate) {
        std::fprintf(stderr, "--rate: a divisor of the clips' 60 frames/s\n");
        return 2;
      }
      gRate.step = 60 / rate;
      gRate.decode = " ! decodebin ! videorate drop-only=true max-rate=" + std::to_string(rate);
      gRate.planted = 0.003 * gRate.step;
    }
    return steadinessMain(data, model, o);
  }
  std::vector<at::CalibratedCamera> cams = at::readCalibration(p2s + "/calibration/Calib_cams01-03.toml");
  at::calibrationToYUp(cams);

  // Frame 0 of each Pose2Sim camera as a photo.
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    cv::VideoCapture video(p2s + "/videos/" + cam + ".mp4");
    cv::Mat frame;
    if (!video.read(frame)) throw std::runtime_error(std::string(cam) + ".mp4: cannot read");
    cv::imwrite(work + "/" + cam + ".png", frame);
  }
  std::vector<Target> targets;
  std::printf("floor from the body (frame 0 as an uncalibrated photo) against the calibration's\n");
  std::printf("  %-6s  %-22s  %-22s  %s\n", "camera", "height: body / calib", "pitch: body / calib", "normals apart");
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    const at::TargetBuild b = at::buildTarget(model, {{work + "/" + cam + ".png", std::nullopt}}, o);
    const std::string dir = work + "/" + cam + ".target";
    at::writeTarget(b, dir);
    targets.push_back({std::string(cam) + " photo", dir, work + "/" + cam + ".png", false});
    const at::Camera& truth = at::calibratedCamera(cams, cam, "calibration").camera;
    const Eigen::Vector3d axis = truth.R.transpose() * Eigen::Vector3d::UnitZ();
    const double truthPitch = std::asin(-axis.y()) * 180 / M_PI;
    // Both floor normals in the camera's frame: ours is the levelled world's +Y.
    const Eigen::Vector3d ours = b.profile.views[0].camera.R * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d theirs = truth.R * Eigen::Vector3d::UnitY();
    std::printf("  %-6s  %5.2f m / %5.2f m        %5.1f deg / %5.1f deg    %5.1f deg\n", cam, b.floor->cameraHeight,
                truth.centre().y(), b.floor->cameraPitchDegrees, truthPitch,
                std::acos(std::clamp(ours.dot(theirs), -1.0, 1.0)) * 180 / M_PI);
  }
  {
    const std::string skier = data + "/images/coco_skier/000000000785.jpg";
    at::writeTarget(at::buildTarget(model, {{skier, std::nullopt}}, o), work + "/skier.target");
    targets.push_back({"skier photo", work + "/skier.target", skier, false});
    std::vector<at::TargetPhoto> photos;
    for (const char* cam : {"cam01", "cam02"}) photos.push_back({work + "/" + cam + ".png", at::calibratedCamera(cams, cam, "calibration")});
    at::writeTarget(at::buildTarget(model, photos, o), work + "/calibrated.target");
    targets.push_back({"cam01+02 calibrated", work + "/calibrated.target", work + "/cam01.png", true});
  }

  // Where the first frame's feet land: BlazePose's ankles in the photo and in the first
  // rendered frame (textured, over the plate).
  std::printf("\nankles of the first rendered frame (02_01, trajectory=fit) against the photo's, by BlazePose\n");
  at::PoseTrackerOptions to;
  to.mask = true;
  to.smoothing = false;
  at::PoseTracker tracker(at::BlazePoseFiles::in(o.poseModelDir, o.variant), to);
  for (const Target& t : targets) {
    cv::Mat bgr = cv::imread(t.photo), rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    double height = 0;
    const auto photo = anklesOf(tracker, rgb, &height);
    const std::vector<cv::Mat> frames =
        pullFrames("filesrc location=" + data + "/mocap/cmu/02_01.bvh ! motionparse ! skelretarget target=" + t.dir +
                   " ! smplposegen target=" + t.dir + " ! smplrender target=" + t.dir +
                   " ! video/x-raw,format=RGBA,framerate=30/1,width=" + std::to_string(rgb.cols) + ",height=" +
                   std::to_string(rgb.rows));
    if (!photo || frames.empty()) continue;
    cv::Mat first;
    cv::cvtColor(frames[0], first, cv::COLOR_RGBA2RGB);
    const auto rendered = anklesOf(tracker, first, nullptr);
    if (!rendered) continue;
    const double d = cv::norm(*rendered - *photo);
    std::printf("  %-20s  %5.1f px apart (%4.1f%% of the person's %4.0f px; %+6.1f across, %+6.1f down)\n", t.name.c_str(), d,
                100 * d / height, height, rendered->x - photo->x, rendered->y - photo->y);
  }

  // Every motion of the data on every target: the whole body in view?
  std::vector<std::string> motions;
  for (const auto& e : fs::directory_iterator(data + "/mocap/cmu"))
    if (e.path().extension() == ".bvh") motions.push_back(e.path().string());
  std::sort(motions.begin(), motions.end());
  if (quick) motions.resize(std::min<size_t>(motions.size(), 3));
  motions.push_back(data + "/video/sports2d/demo.mp4");
  std::printf("\nthe body wholly in view, trajectory=fit (frames in view / frames; the largest box height over the first "
              "frame's, which the pose changes too; the size: a standing body of the target's stature where the feet are, "
              "in pixels, over the same at the start)\n");
  for (const Target& t : targets) {
    const at::TargetProfile p = at::loadTargetProfile(t.dir);
    const at::Camera& c = p.views[p.mainView].camera;
    const int w = c.width / 4 * 2, h = c.height / 4 * 2;  // half size, even
    int inView = 0, total = 0;
    double worstGrowth = 0, worstScale = 0;
    for (const std::string& m : motions) {
      const bool video = fs::path(m).extension() == ".mp4";
      const std::string source = video ? "filesrc location=" + m + " ! decodebin ! videoconvert ! poseestimate"
                                       : "filesrc location=" + m + " ! motionparse";
      std::vector<cv::Mat> masks;
      for (const cv::Mat& f :
           pullFrames(source + " ! skelretarget target=" + t.dir + " ! smplposegen target=" + t.dir + " ! smplrender target=" +
                      t.dir + " background=transparent samples=0 ! video/x-raw,format=RGBA,framerate=30/1,width=" +
                      std::to_string(w) + ",height=" + std::to_string(h)))
        masks.push_back(alphaMask(f));
      // The body's size in the picture, whatever its pose: a standing body of the target's stature
      // at the feet's floor point, in pixels, over the same at the start.
      const at::FloorView view(c, p.stature, Eigen::Vector2d(p.floorAnchor.x(), p.floorAnchor.z()), p.floorAnchor.y());
      double nearest = 0, startDepth = 0;  // here: the largest size and the first
      for (const cv::Mat& joints : pullFrames(source + (video ? " ! application/x-skeleton,layout=smpl-24" : " layout=smpl-24") +
                                                  " ! skelretarget target=" + t.dir,
                                              false)) {
        if (joints.cols < 9 * 4 || joints.at<float>(0, 7 * 4 + 3) <= 0) continue;
        const Eigen::Vector2d feet(0.5 * (joints.at<float>(0, 7 * 4) + joints.at<float>(0, 8 * 4)),
                                   0.5 * (joints.at<float>(0, 7 * 4 + 2) + joints.at<float>(0, 8 * 4 + 2)));
        const double size = view.pixelHeight(feet);
        if (startDepth == 0) startDepth = size;
        nearest = std::max(nearest, size);
      }
      const double scale = startDepth > 0 ? nearest / startDepth : 0;
      worstScale = std::max(worstScale, scale);
      int in = 0;
      double first = 0, largest = 0;
      for (const cv::Mat& mask : masks) {
        const cv::Rect box = cv::boundingRect(mask);
        if (!box.empty() && first == 0) first = box.height;
        largest = std::max(largest, static_cast<double>(box.height));
        in += !box.empty() && box.x > 0 && box.y > 0 && box.x + box.width < w && box.y + box.height < h;
      }
      const double growth = first > 0 ? largest / first : 0;
      worstGrowth = std::max(worstGrowth, growth);
      inView += in;
      total += static_cast<int>(masks.size());
      std::printf("  %-20s  %-26s  %5d / %5zu  %5.1f%%  box height x%.2f  size x%.2f\n", t.name.c_str(),
                  fs::path(m).filename().c_str(), in, masks.size(), masks.empty() ? 0.0 : 100.0 * in / masks.size(), growth, scale);
    }
    std::printf("  %-20s  all: %.1f%% of %d frames in view; largest box height x%.2f, size x%.2f\n\n", t.name.c_str(),
                total ? 100.0 * inView / total : 0.0, total, worstGrowth, worstScale);
  }
  return 0;
}
