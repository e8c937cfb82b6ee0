#include "fit/view_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>

#include "fit/pose_fitter.h"
#include "perception/pose_skeleton.h"
#include "skeleton/layout.h"
#include "skeleton/retarget.h"

namespace at {

namespace {

// smpl-24 joints and the BlazePose landmarks at the same places (limbs and hips).
const std::array<std::pair<int, int>, 12> kJointLandmarks = {{{1, 23}, {2, 24}, {4, 25}, {5, 26}, {7, 27}, {8, 28},
                                                               {16, 11}, {17, 12}, {18, 13}, {19, 14}, {20, 15}, {21, 16}}};

struct Pnp {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

Pnp solvePnp(const JointPositions& joints, const PoseLandmarks& l, const Eigen::Matrix3d& K, double minVisibility,
             int& used) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& [joint, landmark] : kJointLandmarks) {
    if (std::min(l.visibility[landmark], l.presence[landmark]) < minVisibility) continue;
    object.emplace_back(joints[joint].x(), joints[joint].y(), joints[joint].z());
    image.emplace_back(l.image[landmark].x(), l.image[landmark].y());
  }
  used = static_cast<int>(object.size());
  if (used < 6) throw std::runtime_error("too few visible body joints (" + std::to_string(used) + " of 12) to place the camera");
  cv::Mat k(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) k.at<double>(r, c) = K(r, c);
  cv::Mat rvec, tvec;
  cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP);
  cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  Pnp p;
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  p.R = r.norm() < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
  p.t = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return p;
}

}  // namespace

void imageJointTargets(const PoseLandmarks& l, double minVisibility, std::array<Eigen::Vector2d, kBodyJoints>& pixels,
                       std::array<double, kBodyJoints>& confidence) {
  for (int j = 0; j < kBodyJoints; ++j) pixels[j].setZero(), confidence[j] = 0;
  for (const auto& [joint, landmark] : kJointLandmarks) {
    pixels[joint] = l.image[landmark].head<2>();
    confidence[joint] = std::min(l.visibility[landmark], l.presence[landmark]) >= minVisibility ? 1.0 : 0.0;
  }
}

ImageJoints landmarkImageJoints(const PoseLandmarks& l, const Camera& camera, double minVisibility) {
  ImageJoints image;
  image.K = camera.K;
  image.R = camera.R;
  image.t = camera.t;
  imageJointTargets(l, minVisibility, image.pixels, image.confidence);
  return image;
}

ImageJoints imageJointsOf(const Skeleton& image, const Camera& camera, double weight) {
  const JointLayout& smpl = jointLayout("smpl-24");
  const Skeleton s = convertLayout(image, smpl);
  ImageJoints out;
  out.K = camera.K;
  out.R = camera.R;
  out.t = camera.t;
  out.weight = weight;
  for (int j = 0; j < kBodyJoints; ++j) {
    out.pixels[j] = s.position[j].head<2>();
    const bool own = image.layout == &smpl || image.layout->indexOf(smpl.landmarks[j]) >= 0;
    out.confidence[j] = own && s.valid(j) ? std::min(1.0, s.confidence[j]) : 0.0;
  }
  return out;
}

double imageJointsError(const ImageJoints& image, const JointPositions& joints) {
  double sum = 0;
  int n = 0;
  for (int j = 0; j < kBodyJoints; ++j) {
    if (image.confidence[j] <= 0) continue;
    const Eigen::Vector3d q = image.K * (image.R * joints[j] + image.t);
    if (q.z() <= 0) continue;
    sum += (q.head<2>() / q.z() - image.pixels[j]).squaredNorm();
    ++n;
  }
  return n ? std::sqrt(sum / n) : 0.0;
}

ViewFit fitView(const BodyModel& m, const std::vector<double>& shape, const PoseLandmarks& l, int width, int height,
                const std::optional<Camera>& known, const ViewFitOptions& options) {
  if (!l.found) throw std::runtime_error("no person in the photo");
  PoseFitOptions fo;
  fo.prior = options.prior;
  fo.temporalWeight = 0;
  PoseFitter fitter(m, shape, fo);
  // World landmarks on the model's bones, feet midpoint at the origin.
  const Skeleton world = convertLayout(skeletonFromPose(l, SkeletonSpace::World, options.minVisibility), jointLayout("smpl-24"));
  RetargetOptions ro;
  ro.footLock = false;
  ro.targetBranches = true;
  ro.startPoint = Eigen::Vector2d::Zero();
  Retargeter retargeter(fitter.restSkeleton(), ro);
  const Skeleton target = retargeter.process(world, 0.0);
  if (target.empty()) throw std::runtime_error("the person's feet are not found: the body cannot stand");
  PoseFit fit = fitter.fit(target);

  ViewFit out;
  Camera& cam = out.camera;
  cam.width = width;
  cam.height = height;
  if (known) {
    cam.K = known->K;
  } else {
    const double f = options.focalPixels > 0 ? options.focalPixels
                                             : 0.5 * height / std::tan(options.verticalFovDegrees * M_PI / 360.0);
    cam.K << f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1;
  }
  for (int pass = 0; pass <= options.refinements; ++pass) {
    const Pnp p = solvePnp(fit.joints, l, cam.K, options.minVisibility, out.jointsUsed);
    cam.R = p.R;
    cam.t = p.t;
    if (pass == options.refinements) break;
    // The image joints in this camera pull the pose (eq. 10).
    const ImageJoints image = landmarkImageJoints(l, cam, options.minVisibility);
    fitter.reset();
    fit = fitter.fit(target, &image);
  }
  out.pose = fit.pose;
  out.translation = fit.translation;
  // Reprojection error of the joints used.
  double sum = 0;
  int n = 0;
  for (const auto& [joint, landmark] : kJointLandmarks) {
    if (std::min(l.visibility[landmark], l.presence[landmark]) < options.minVisibility) continue;
    sum += (cam.project(fit.joints[joint]) - l.image[landmark].head<2>()).squaredNorm();
    ++n;
  }
  out.reprojectionRms = n ? std::sqrt(sum / n) : 0;
  if (known) {
    // The body is where the known camera says: world_from_body = known^-1 * camera_from_body.
    moveViewWorld(out, known->R.transpose() * cam.R, known->R.transpose() * (cam.t - known->t), fitter.restJoints()[0]);
    out.camera.R = known->R;  // exactly the calibration's, not a product's rounding
    out.camera.t = known->t;
  }
  return out;
}

namespace {

// The point that the views' rays through `pixels` pass closest to, in the algebraic (DLT) sense;
// nullopt when it is behind a camera or its reprojection strays (the views disagree on it).
std::optional<Eigen::Vector3d> triangulate(const std::vector<const Camera*>& cameras, const std::vector<Eigen::Vector2d>& pixels) {
  Eigen::MatrixXd a(2 * cameras.size(), 4);
  for (std::size_t v = 0; v < cameras.size(); ++v) {
    Eigen::Matrix<double, 3, 4> p;
    p << cameras[v]->R, cameras[v]->t;
    p = cameras[v]->K * p;
    // Rows scaled by the focal length, so views of other sizes weigh alike.
    const double f = std::max(1.0, cameras[v]->K(0, 0));
    a.row(2 * v) = (pixels[v].x() * p.row(2) - p.row(0)) / f;
    a.row(2 * v + 1) = (pixels[v].y() * p.row(2) - p.row(1)) / f;
  }
  const Eigen::Vector4d h = Eigen::JacobiSVD<Eigen::MatrixXd>(a, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return std::nullopt;
  const Eigen::Vector3d x = h.head<3>() / h.w();
  for (std::size_t v = 0; v < cameras.size(); ++v) {
    const Eigen::Vector3d c = cameras[v]->R * x + cameras[v]->t;
    if (c.z() <= 0.05) return std::nullopt;
    // A landmark the views put more than 3% of the image apart is not one point.
    if ((cameras[v]->project(x) - pixels[v]).norm() > 0.03 * std::max(cameras[v]->width, cameras[v]->height)) return std::nullopt;
  }
  return x;
}

}  // namespace

MomentFit fitMoment(const BodyModel& m, const std::vector<double>& shape, const std::vector<MomentView>& views,
                    const ViewFit& start, const ViewFitOptions& options) {
  Skeleton seen(jointLayout("blazepose-33"));
  MomentFit out;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    std::vector<const Camera*> cameras;
    std::vector<Eigen::Vector2d> pixels;
    double visibility = 0;
    for (const MomentView& v : views) {
      const PoseLandmarks& l = *v.landmarks;
      const double vis = std::min(l.visibility[i], l.presence[i]);
      if (!l.found || vis < options.minVisibility) continue;
      cameras.push_back(&v.camera);
      pixels.push_back(l.image[i].head<2>());
      visibility += vis;
    }
    seen.confidence[i] = 0;
    if (cameras.size() < 2) continue;
    const std::optional<Eigen::Vector3d> x = triangulate(cameras, pixels);
    if (!x) continue;
    seen.position[i] = *x;
    seen.confidence[i] = visibility / cameras.size();
    ++out.triangulated;
  }
  int limbs = 0;
  for (const auto& [joint, landmark] : kJointLandmarks) limbs += seen.confidence[landmark] > 0;
  if (limbs < 6)
    throw std::runtime_error("the views agree on only " + std::to_string(limbs) +
                             " of 12 limb joints: they do not show one moment, or the calibration does not fit them");
  std::vector<ImageJoints> images;
  for (const MomentView& v : views) images.push_back(landmarkImageJoints(*v.landmarks, v.camera, options.minVisibility));
  PoseFitOptions fo;
  fo.prior = options.prior;
  fo.temporalWeight = 0;
  PoseFitter fitter(m, shape, fo);
  fitter.warmStart(start.pose, start.translation);
  const PoseFit fit = fitter.fit(seen, images);
  out.pose = fit.pose;
  out.translation = fit.translation;
  out.landmarks = seen;
  for (const ImageJoints& image : images) out.reprojectionRms.push_back(imageJointsError(image, fit.joints));
  return out;
}

void moveViewWorld(ViewFit& fit, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& rootRest) {
  const double angle = fit.pose[0].norm();
  const Eigen::Matrix3d root = angle < 1e-12 ? Eigen::Matrix3d::Identity()
                                             : Eigen::AngleAxisd(angle, fit.pose[0] / angle).toRotationMatrix();
  const Eigen::AngleAxisd placed(R * root);
  fit.pose[0] = placed.angle() * placed.axis();
  fit.translation = R * (rootRest + fit.translation) + t - rootRest;
  // x_cam = Rc X + tc = Rc R^T (X' - t) + tc.
  fit.camera.R = fit.camera.R * R.transpose();
  fit.camera.t = fit.camera.t - fit.camera.R * t;
}

ViewFloor levelViewOnFloor(const BodyModel& m, const Vertices& shaped, const JointPositions& rest, ViewFit& fit) {
  const PosedSkeleton posed = forwardKinematics(m, rest, fit.pose, fit.translation);
  const Vertices skinned = skin(m, shaped, rest, posed, fit.pose);
  const Eigen::Vector3d& leftAnkle = posed.joints[7], &rightAnkle = posed.joints[8];
  const Eigen::Vector3d ankles = 0.5 * (leftAnkle + rightAnkle);
  const Eigen::Vector3d shoulders = 0.5 * (posed.joints[16] + posed.joints[17]);
  // A standing body's weight line is vertical; the feet both touch the floor, so the line between
  // them lies in it and the up direction is perpendicular to it.
  Eigen::Vector3d up = (shoulders - ankles).normalized();
  const Eigen::Vector3d across = rightAnkle - leftAnkle;
  if (across.norm() > 0.05) {
    const Eigen::Vector3d a = across.normalized();
    up = (up - up.dot(a) * a).normalized();
  }
  ViewFloor floor;
  floor.up = up;
  // Level: the shortest rotation taking `up` to +Y (the heading stays), soles at y = 0.
  const Eigen::Matrix3d R = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitY()).toRotationMatrix();
  double sole = std::numeric_limits<double>::infinity();
  for (int i = 0; i < skinned.rows(); ++i) sole = std::min(sole, skinned.row(i).cast<double>().dot(up));
  const Eigen::Vector3d ground = ankles - (ankles.dot(up) - sole) * up;  // on the floor, under the feet
  moveViewWorld(fit, R, -R * ground, rest[0]);
  const Eigen::Vector3d centre = fit.camera.centre();
  floor.cameraHeight = centre.y();
  const Eigen::Vector3d axis = fit.camera.R.transpose() * Eigen::Vector3d::UnitZ();  // optical axis in the world
  floor.cameraPitchDegrees = std::asin(std::clamp(-axis.y(), -1.0, 1.0)) * 180.0 / M_PI;
  return floor;
}

}  // namespace at
