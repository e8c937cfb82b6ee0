// A body pose refined against person masks in calibrated cameras (the silhouette term of
// SMPLify-style and Video Avatars-style fitting, here for a pose that comes from keypoints):
// keypoints put the limbs a few centimetres off where the cameras see them, and the outline
// shows it. Each round renders the body into every view, matches its outline with the mask both
// ways (fit/silhouette_match.h: the rim by the mask's signed distance, the mask's boundary to the
// nearest rim vertex), and moves the pose so the matched rim vertices reach their targets along
// their normals (point to line, so the outline may slide along itself): Eigen's
// Levenberg-Marquardt over the root translation and the rotations of the trunk, head and limbs
// down to the knees and elbows (masks are rough at hands and feet), held near the start pose,
// near the previous frame's correction, and with the ankles and feet where they were (the
// retargeting stood them on the floor), and what no view sees (depth along a line of sight the
// cameras share) where the start put it. The shape and clothing offsets are held.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "common/camera.h"

namespace at {

struct SilhouetteView {
  Camera camera;
  cv::Mat mask;  // CV_8U at the camera's size, non-zero on the person
};

struct SilhouettePoseOptions {
  int silhouetteHeight = 360;    // pixels the masks are compared at
  int rounds = 4;                // match, solve
  int evaluationsPerRound = 40;
  double poseWeight = 10;        // per squared radian from the start pose, against a squared pixel of mean outline error per view
  double translationWeight = 100;   // per squared metre from the start place
  // Per squared radian (and metre) the correction changes from the previous frame's: a change of
  // 1/30 rad costs about a squared pixel of mean outline error (the masks' own jitter stays out).
  double temporalWeight = 1000;
  double footWeight = 2000;      // per squared metre the ankles and feet move
  // Per squared metre a joint moves along a direction the views do not see: two cameras that face
  // each other share one line of sight, and an outline says nothing about depth along it, so what
  // the silhouettes cannot place stays where the start put it (0: no hold).
  double unseenWeight = 1000;
  double robustPixels = 2;       // matches further than this count less (Huber, at the comparison size)
  double maxMatchFraction = 1.0 / 30;  // of the comparison height: a match further than this is a wrong mask, not a pose error
};

// The correction a refinement made (refined minus start, per joint and the root translation):
// the next frame's temporal term holds its own correction near it.
struct PoseCorrection {
  BodyPose rotation = restPose();  // zero vectors: no correction
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

struct SilhouettePoseFit {
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  PoseCorrection correction;
  double iouBefore = 0, iouAfter = 0;  // mean over the views, at the comparison size
  std::vector<double> viewIouBefore, viewIouAfter;  // each view's
  int matches = 0;                     // outline matches in the last round, all views
  // false: the refinement did not raise the IoU; the start is returned, or where the previous
  // frame's correction applied to it keeps the IoU, that (`carried`), so a frame the refinement
  // misses does not jump back to the keypoints' pose.
  bool kept = false;
  bool carried = false;
};

// How poorly calibrated cameras see a point move, as a symmetric matrix H: |H d|^2 is the hold
// on a motion d, 1 along a direction no view sees (one camera's depth; the common line of sight of
// two cameras that face each other), 0 across what they see, nothing for two at right angles.
Eigen::Matrix3d unseenMotionHold(const std::vector<Camera>& cameras, const Eigen::Vector3d& point);

// `shaped`: the body's skin vertices with any clothing offsets (withSurfaceOffsets); `rest`: the
// rest joints of the bare shaped body (regressJoints); `start`, `translation`: the pose to refine.
SilhouettePoseFit refinePoseToSilhouettes(const BodyModel& m, const Vertices& shaped, const JointPositions& rest,
                                         const BodyPose& start, const Eigen::Vector3d& translation,
                                         const std::vector<SilhouetteView>& views, const PoseCorrection* previous = nullptr,
                                         const SilhouettePoseOptions& options = {});

}  // namespace at
