#include "skeleton/retarget.h"

#include <algorithm>
#include <stdexcept>

#include <Eigen/SVD>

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
  sourceLegSum_ = 0.0;
  sourceLegCount_ = 0;
  ratio_ = 1.0;
  lastDirections_.assign(layout_->size(), Eigen::Vector3d(0, -1, 0));
  haveLastDirection_.assign(layout_->size(), false);
  detector_.reset();
  lock_.reset();
  contacts_ = {};
}

Skeleton Retargeter::process(const Skeleton& source, double dt) {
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

  // Rebuild from the root (eq. 6), then place the feet midpoint on the scaled source trajectory.
  out.position = rebuildFromRoot(*layout_, rootJoint_, Eigen::Vector3d::Zero(), dir.direction, lengths);
  const Eigen::Vector3d srcMid = 0.5 * (source.position[leftAnkle_] + source.position[rightAnkle_]);
  if (!started_) {
    sourceStartMid_ = srcMid;
    started_ = true;
  }
  Eigen::Vector3d start(sourceStartMid_.x(), ratio_ * sourceStartMid_.y(), sourceStartMid_.z());
  if (options_.startPoint) {
    start.x() = options_.startPoint->x();
    start.z() = options_.startPoint->y();
  }
  const Eigen::Vector3d wantMid = start + ratio_ * (srcMid - sourceStartMid_);
  const Eigen::Vector3d haveMid = 0.5 * (out.position[leftAnkle_] + out.position[rightAnkle_]);
  const Eigen::Vector3d shift = wantMid - haveMid;
  for (auto& p : out.position) p += shift;

  contacts_ = detector_.update(out, dt);
  if (options_.footLock) lock_.apply(out, contacts_);
  return out;
}

}  // namespace at
