#include "skeleton/retarget.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "skeleton/trajectory.h"

namespace at {

Retargeter::Retargeter(const BoneLengths& target, RetargetOptions options)
    : target_(target),
      options_(options),
      layout_(target.layout),
      detector_(*target.layout, target.legLength(), options.contact),
      lock_(*target.layout, options.contact) {
  if (!layout_) throw std::invalid_argument("target bone lengths without a layout");
  leftAnkle_ = layout_->indexOf(Landmark::LAnkle);
  rightAnkle_ = layout_->indexOf(Landmark::RAnkle);
  pelvis_ = layout_->indexOf(Landmark::Pelvis);
  leftHip_ = layout_->indexOf(Landmark::LHip);
  rightHip_ = layout_->indexOf(Landmark::RHip);
  if (leftAnkle_ < 0 || rightAnkle_ < 0) throw std::invalid_argument("layout " + layout_->name + " has no ankles");
  rootJoint_ = options.root == RetargetRoot::LeftFoot ? leftAnkle_ : layout_->root();
  options_.smoothing = std::clamp(options_.smoothing, 0.0, 0.95);
  reset();
}

Retargeter::Retargeter(const Skeleton& target, RetargetOptions options) : Retargeter(measureBoneLengths(target), options) {
  setTargetDirections(target);
}

void Retargeter::setTargetDirections(const Skeleton& target) {
  if (target.layout != layout_) throw std::invalid_argument("target skeleton layout differs from the target lengths'");
  targetDirections_ = measureBoneDirections(target);
}

void Retargeter::reset() {
  started_ = false;
  turn_ = 0.0;
  recentrePull_ = 1.0;
  startHeight_ = startFeetHeight_ = groundOffset_ = 0.0;
  lastRaw_.setZero();
  confined_.setZero();
  pelvisOffset_.setZero();
  sourceLegSum_ = 0.0;
  sourceLegCount_ = 0;
  ratio_ = 1.0;
  lastDirections_.assign(layout_->size(), Eigen::Vector3d(0, -1, 0));
  haveLastDirection_.assign(layout_->size(), false);
  detector_.reset();
  lock_.reset();
  contacts_ = {};
}

// The direction a skeleton faces on the floor (radians about +Y, 0 = +Z): across the hips and
// the shoulders, left to right, turned a quarter to the front; none without them.
std::optional<double> Retargeter::facingYaw(const Skeleton& s) const {
  Eigen::Vector3d across = Eigen::Vector3d::Zero();
  for (const auto& [l, r] : {std::pair{Landmark::LHip, Landmark::RHip}, std::pair{Landmark::LShoulder, Landmark::RShoulder}}) {
    const int a = layout_->indexOf(l), b = layout_->indexOf(r);
    if (a >= 0 && b >= 0 && s.valid(a) && s.valid(b)) across += s.position[a] - s.position[b];
  }
  // Left minus right points to the body's left; its front is left x up.
  const Eigen::Vector3d front = across.cross(Eigen::Vector3d::UnitY());
  if (std::hypot(front.x(), front.z()) < 1e-6) return std::nullopt;
  return std::atan2(front.x(), front.z());
}

Skeleton Retargeter::process(const Skeleton& source, double dt, const FootContacts* planted) {
  if (source.layout != layout_) throw std::invalid_argument("source layout differs from the target's");
  const int n = layout_->size();
  Skeleton out(*layout_);
  out.confidence = source.confidence;
  if (!source.valid(leftAnkle_) || !source.valid(rightAnkle_)) {
    // Without both feet there is no fixed point: pass the frame on as "no person".
    std::fill(out.confidence.begin(), out.confidence.end(), 0.0);
    return out;
  }

  // Leg-length ratio, from the running mean of the source's legs.
  const BoneLengths src = measureBoneLengths(source);
  const double srcLeg = src.legLength();
  if (srcLeg > 1e-6) {
    sourceLegSum_ += srcLeg;
    ++sourceLegCount_;
  }
  const double tgtLeg = target_.legLength();
  if (sourceLegCount_ > 0 && tgtLeg > 0) ratio_ = tgtLeg / (sourceLegSum_ / sourceLegCount_);

  // Directions from the source (eq. 5), lengths from the target.
  BoneDirections dir = measureBoneDirections(source);
  std::vector<double> lengths(n, 0.0);
  for (int j = 0; j < n; ++j) {
    if (layout_->parents[j] < 0) continue;
    lengths[j] = target_.known[j] ? target_.length[j] : src.length[j] * ratio_;
    if (!dir.known[j]) {
      // Missing or zero-length in the source: keep the last direction seen.
      dir.direction[j] = lastDirections_[j];
    } else if (options_.smoothing > 0 && haveLastDirection_[j]) {
      const Eigen::Vector3d blended = (1.0 - options_.smoothing) * dir.direction[j] + options_.smoothing * lastDirections_[j];
      if (blended.norm() > 1e-9) dir.direction[j] = blended.normalized();
    }
    if (dir.known[j] || haveLastDirection_[j]) {
      lastDirections_[j] = dir.direction[j];
      haveLastDirection_[j] = true;
    }
  }

  if (options_.targetBranches && !targetDirections_.direction.empty()) {
    // Branches keep the target's angles: the best rotation of the target's child directions onto
    // the source's, applied to the target's.
    const auto children = layout_->children();
    for (int j = 0; j < n; ++j) {
      if (children[j].size() < 2) continue;
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      int used = 0;
      for (int c : children[j])
        if (targetDirections_.known[c]) {
          cov += lengths[c] * dir.direction[c] * targetDirections_.direction[c].transpose();
          ++used;
        }
      if (used < 2) continue;
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
      if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
      const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
      for (int c : children[j])
        if (targetDirections_.known[c]) dir.direction[c] = r * targetDirections_.direction[c];
    }
  }

  const bool grounded = options_.trajectory != TrajectoryMode::Keep;
  if (!started_ && grounded && options_.startYaw) {
    // Turn the whole motion so that its first frame faces where the target faced.
    if (const auto yaw = facingYaw(source)) turn_ = std::remainder(*options_.startYaw - *yaw, 2 * M_PI);
  }
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(turn_, Eigen::Vector3d::UnitY()).toRotationMatrix();
  if (turn_ != 0.0)
    for (int j = 0; j < n; ++j) dir.direction[j] = turn * dir.direction[j];

  // Rebuild from the root (eq. 6), then place the feet midpoint on the scaled source trajectory.
  out.position = rebuildFromRoot(*layout_, rootJoint_, Eigen::Vector3d::Zero(), dir.direction, lengths);
  // The fixed point ("Mid" below): the feet's midpoint, or the pelvis (then kept on the ground
  // by the feet slowly, below).
  const auto feetOf = [&](const Skeleton& s) -> Eigen::Vector3d {
    return 0.5 * (s.position[leftAnkle_] + s.position[rightAnkle_]);
  };
  const auto fixedPointOf = [&](const Skeleton& s) -> Eigen::Vector3d {
    if (options_.fixedPoint == FixedPoint::Pelvis) {
      if (pelvis_ >= 0 && s.valid(pelvis_)) return s.position[pelvis_];
      if (leftHip_ >= 0 && rightHip_ >= 0 && s.valid(leftHip_) && s.valid(rightHip_))
        return 0.5 * (s.position[leftHip_] + s.position[rightHip_]);
    }
    return feetOf(s);
  };
  const Eigen::Vector3d srcMid = fixedPointOf(source);
  const Eigen::Vector3d haveMid = fixedPointOf(out);
  const bool first = !started_;
  const Eigen::Vector3d srcFeet = feetOf(source), haveFeet = feetOf(out);
  if (first) {
    sourceStartMid_ = srcMid;
    sourceStartFeet_ = srcFeet;
    const double lowerAnkle = std::min(out.position[leftAnkle_].y(), out.position[rightAnkle_].y());
    if (grounded && options_.floorHeight) {
      // The lower ankle at its height above the target's floor.
      startHeight_ = *options_.floorHeight + options_.ankleHeight - (lowerAnkle - haveMid.y());
      startFeetHeight_ = *options_.floorHeight + options_.ankleHeight - (lowerAnkle - haveFeet.y());
    } else {
      startHeight_ = ratio_ * srcMid.y();
      startFeetHeight_ = ratio_ * srcFeet.y();
    }
    if (pelvis_ >= 0) pelvisOffset_ = Eigen::Vector2d(out.position[pelvis_].x() - haveMid.x(), out.position[pelvis_].z() - haveMid.z());
    started_ = true;
  }
  const bool onFloor = grounded && options_.floorHeight.has_value();
  Eigen::Vector3d start(sourceStartMid_.x(), onFloor ? startHeight_ : ratio_ * sourceStartMid_.y(), sourceStartMid_.z());
  if (options_.startPoint) {
    start.x() = options_.startPoint->x();
    start.z() = options_.startPoint->y();
  }
  Eigen::Vector3d wantMid = start + ratio_ * (turn * (srcMid - sourceStartMid_));
  const Eigen::Vector2d raw(wantMid.x(), wantMid.z());
  if (options_.trajectory == TrajectoryMode::Fit && options_.floorSlack) {
    // The path, step by step, kept where the camera sees the whole body as it is in this frame:
    // its joints around the feet midpoint, grown by the flesh around them.
    const double floorY = options_.floorHeight.value_or(0.0);
    Eigen::AlignedBox3d body;
    for (int j = 0; j < n; ++j)
      if (out.valid(j))
        body.extend(Eigen::Vector3d(out.position[j].x() - haveMid.x(), out.position[j].y() + wantMid.y() - haveMid.y() - floorY,
                                    out.position[j].z() - haveMid.z()));
    body.min() -= Eigen::Vector3d(0.15, 0.0, 0.15);
    body.max() += Eigen::Vector3d(0.15, 0.15, 0.15);  // the head's top above its joint, hands, heels
    body.min().y() = std::min(body.min().y(), 0.0);
    // The box as it reaches out over a moment, not frame by frame: each frame's limbs would
    // move the room left, and with it the path.
    if (first || !(dt > 0) || options_.reachSeconds <= 0) {
      reach_ = body;
    } else {
      const double a = 1 - std::exp(-dt / options_.reachSeconds);
      reach_.min() += a * (body.min() - reach_.min());
      reach_.max() += a * (body.max() - reach_.max());
    }
    const FloorSlack slack = [&](const Eigen::Vector2d& p) { return options_.floorSlack(p, reach_); };
    if (first) confined_ = Eigen::Vector2d(start.x(), start.z());
    else confined_ = confineStep(slack, confined_, raw - lastRaw_);
    // Pulled back towards more room while no foot is planted (the contacts of the frame before):
    // a body pulled while it stands slides its planted feet over the picture's floor. The pull
    // eases in and out over `recentreEase` so that it starts and stops without a jolt.
    const FootContacts& standing = planted ? *planted : contacts_;
    const bool onAFoot = standing.planted[0] || standing.planted[1];
    if (first) recentrePull_ = onAFoot ? 0.0 : 1.0;
    else if (dt > 0)
      recentrePull_ += (1 - std::exp(-dt / std::max(1e-3, options_.recentreEase))) * ((onAFoot ? 0.0 : 1.0) - recentrePull_);
    if (dt > 0 && options_.recentreSpeed > 0 && recentrePull_ > 1e-3)
      confined_ = recentre(slack, confined_, recentrePull_ * options_.recentreSpeed * dt);
    wantMid.x() = confined_.x();
    wantMid.z() = confined_.y();
  }
  lastRaw_ = raw;
  Eigen::Vector3d shift = wantMid - haveMid;
  if (options_.trajectory == TrajectoryMode::InPlace) {
    // The pelvis stays over where it started.
    const Eigen::Vector3d& p = pelvis_ >= 0 ? out.position[pelvis_] : haveMid;
    shift.x() = start.x() + pelvisOffset_.x() - p.x();
    shift.z() = start.z() + pelvisOffset_.y() - p.z();
  }
  if (options_.fixedPoint == FixedPoint::Pelvis) {
    // Where the feet's midpoint would put the body in height, followed with a time constant of
    // `groundSeconds`: the feet stay on the ground (the target's legs and the source's pelvis
    // disagree slowly) and their shake stays out of the body.
    const double feetShift = startFeetHeight_ + ratio_ * (srcFeet.y() - sourceStartFeet_.y()) - haveFeet.y();
    const double apart = feetShift - shift.y();
    if (first) groundOffset_ = apart;
    else groundOffset_ += (1 - std::exp(-std::max(0.0, dt) / options_.groundSeconds)) * (apart - groundOffset_);
    shift.y() += groundOffset_;
  }
  for (auto& p : out.position) p += shift;

  contacts_ = planted ? *planted : detector_.update(out, dt);
  if (options_.footLock) lock_.apply(out, contacts_, dt);
  return out;
}

}  // namespace at
