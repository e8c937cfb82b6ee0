// Skeleton -> body pose (the paper's "Body Model Generation", eq. 9-13, fitted instead of
// learned): per frame, the pose theta and root translation that bring the model's joints onto
// the skeleton's (3D L2, confidence-weighted), held near theta(t-1) by a temporal term (the
// paper's "temporal connection") and warm-started from it. Solved with Eigen's
// Levenberg-Marquardt and an analytic Jacobian: d p_k / d theta_a = -[p_k - p_a]x W_a Jr(theta_a).
//
// With a PosePrior the mixture's best component adds -log N(theta) (eq. 12) to the loss.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "body/body_model.h"
#include "skeleton/foot_contact.h"
#include "skeleton/skeleton.h"

namespace at {

struct PosePrior;
struct PoseFitTerms;

struct PoseFitOptions {
  double temporalWeight = 0.05;  // pull of theta(t-1), per radian, relative to a metre of joint error
  double restWeight = 1e-4;      // a faint pull towards the rest pose, so unobservable twist stays put
  const PosePrior* prior = nullptr;  // eq. 12's Gaussian mixture; nullptr: none
  double priorWeight = 1e-5;         // lambda_theta of eq. 13
  double limitWeight = 1.0;          // joint limits: rotation angle beyond the joint's range
  double derivedJointWeight = 0.25;  // joints the input layout does not have (derived: spine points, ...)
  // The pelvis, and the ankles and feet of planted feet, count this much more than other joints:
  // where the model cannot follow every joint of a frame (the prior, the temporal pull, a layout
  // it does not share), the miss goes to the limbs and not to the body's path and its standing
  // feet, which the skeleton has steadied and held and where a miss shows as a pop or a slide.
  // (A skeleton whose pelvis shakes as much as its other joints would pass that shake to the
  // whole body: 1 weighs it as any joint.)
  double anchorWeight = 10.0;
  int maxEvaluations = 60;
};

// Image-space joints of the same frame (eq. 10): pixels in a camera with the OpenCV model
// (x right, y down, z forward; intrinsics K, world-to-camera R, t). L1 (smoothed) loss.
struct ImageJoints {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector2d, kBodyJoints> pixels{};
  std::array<double, kBodyJoints> confidence{};  // 0: not seen
  // lambda_2d of eq. 13. Pixels are scaled to metres at the subject's depth, so this is not the
  // paper's 10 (its units differ): 0.1 keeps depth from the 3D joints and x, y from the image.
  double weight = 0.1;
  double smoothing = 1.0;                        // pixels below which the loss turns quadratic
};

struct PoseFit {
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  JointPositions joints{};    // the model's posed joints
  double rmsError = 0.0;      // metres, over the joints with weight
  int evaluations = 0;
};

class PoseFitter {
 public:
  PoseFitter(const BodyModel& model, const std::vector<double>& shape, PoseFitOptions options = {});
  ~PoseFitter();

  // Fits one frame of a stream. The skeleton may be in any layout (it is read through smpl-24
  // landmarks); joints with confidence 0 are left out.
  // `planted`: the feet standing in this frame (their joints anchored as the pelvis is).
  PoseFit fit(const Skeleton& target, const ImageJoints* image = nullptr, const FootContacts* planted = nullptr);
  // The same with several views of the frame (calibrated cameras that saw one moment): each
  // view's image term as eq. 10, summed.
  PoseFit fit(const Skeleton& target, const std::vector<ImageJoints>& images, const FootContacts* planted = nullptr);
  void reset();
  // The next fit starts from this pose and place (as from a previous frame: with the temporal
  // term, it also pulls).
  void warmStart(const BodyPose& pose, const Eigen::Vector3d& translation);

  const JointPositions& restJoints() const { return rest_; }
  // The model's rest skeleton as a smpl-24 Skeleton (its bone lengths are what skelretarget needs).
  Skeleton restSkeleton() const;

 private:
  // Both fits: `views` image terms from `images` on (none: the 3D joints alone).
  PoseFit fitViews(const Skeleton& target, const ImageJoints* images, std::size_t views, const FootContacts* planted);
  const BodyModel& model_;
  PoseFitOptions options_;
  JointPositions rest_;
  bool havePrevious_ = false;
  PoseFit previous_;
  // The merged temporal/rest/prior pulls, first frame and later frames (built on first use).
  std::unique_ptr<PoseFitTerms> termsFirst_, termsTemporal_;
};

}  // namespace at
