// A photo -> the body's pose and the camera (the first half of the target step, DESIGN.md
// "Fitting"): BlazePose's world landmarks, put on the model's bones, give the pose (3D joint
// fit with the prior); the image landmarks then give the camera by PnP against the model's
// joints, and the pose is refined with the image joints (eq. 10) in that camera. With a known
// camera (a calibration) the body is placed in that camera's world; without one, the body
// stands at the origin and the camera is found, with a default field of view.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "body/body_model.h"
#include "fit/pose_fitter.h"
#include "perception/blazepose.h"
#include "common/camera.h"

namespace at {

struct PosePrior;

struct ViewFitOptions {
  double verticalFovDegrees = 50.0;  // without a known camera (a phone's main camera, upright)
  double focalPixels = 0;            // > 0: the focal length without a known camera (from EXIF)
  const PosePrior* prior = nullptr;
  double minVisibility = 0.5;        // image landmarks used for the camera and the refinement
  int refinements = 2;
};

struct ViewFit {
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Camera camera;
  double reprojectionRms = 0;  // pixels, over the body joints used
  int jointsUsed = 0;
};

// The smpl-24 joints BlazePose sees directly (hips, knees, ankles, shoulders, elbows, wrists):
// their image positions and 1 where the landmark is visible enough, else 0 (other joints: 0).
void imageJointTargets(const PoseLandmarks& l, double minVisibility, std::array<Eigen::Vector2d, kBodyJoints>& pixels,
                       std::array<double, kBodyJoints>& confidence);
// Those joints with the camera that saw them: the pose fit's image term (eq. 10) for one view.
ImageJoints landmarkImageJoints(const PoseLandmarks& l, const Camera& camera, double minVisibility);

// The image-joint term from a skeleton in image space (any layout) and the camera that saw it:
// the smpl-24 joints the skeleton's layout has itself (derived ones, such as spine points, are
// left out: they are not where the model's are), with the skeleton's confidences.
ImageJoints imageJointsOf(const Skeleton& image, const Camera& camera, double weight);
// RMS distance (pixels) between the joints' projections and the image joints they have.
double imageJointsError(const ImageJoints& image, const JointPositions& joints);

// The floor of a photo without a calibration, from the target's own body (standing on it).
struct ViewFloor {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // the floor's normal, in the fit's old world
  double cameraHeight = 0;                        // metres above the floor
  double cameraPitchDegrees = 0;                  // the optical axis below the horizon (+: looking down)
};

// Moves a view's world: X' = R X + t (the body and the camera alike; the image is unchanged).
// `rootRest`: the body's rest root joint (the translation is relative to it).
void moveViewWorld(ViewFit& fit, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& rootRest);

// Puts an uncalibrated view's world on the target's floor: +Y along the body's up (ankles to
// shoulders, made perpendicular to the line between the feet, which both stand on the floor),
// the floor (the soles) at y = 0 and the point between the feet at x = z = 0; the body's heading
// and the camera relative to the body are kept. Returns the floor as the camera sees it.
// `shaped`, `rest`: the body's shaped vertices and rest joints (shapedVertices, regressJoints).
ViewFloor levelViewOnFloor(const BodyModel& m, const Vertices& shaped, const JointPositions& rest, ViewFit& fit);

// Throws std::runtime_error when the photo has no person or too few visible joints.
ViewFit fitView(const BodyModel& m, const std::vector<double>& shape, const PoseLandmarks& pose, int width, int height,
                const std::optional<Camera>& known = std::nullopt, const ViewFitOptions& options = {});

// Views of one moment in calibrated cameras (photos taken together, synchronised cameras): one
// pose and place for all of them. BlazePose's image landmarks are triangulated (DLT) where two
// or more views see them, and the body is fitted to those points in the calibration's world and
// to every view's image joints (eq. 10), starting from `start` (e.g. one view's own fit). The
// body's size is then the images' own, not a monocular guess. Throws std::runtime_error when
// fewer than 6 of the limb joints can be triangulated.
struct MomentView {
  const PoseLandmarks* landmarks = nullptr;
  Camera camera;
};
struct MomentFit {
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  std::vector<double> reprojectionRms;  // pixels, per view, over the limb joints it sees
  Skeleton landmarks;                   // the triangulated landmarks (blazepose-33, the world)
  int triangulated = 0;                 // BlazePose landmarks seen by two or more views
};
MomentFit fitMoment(const BodyModel& m, const std::vector<double>& shape, const std::vector<MomentView>& views,
                    const ViewFit& start, const ViewFitOptions& options = {});

}  // namespace at
