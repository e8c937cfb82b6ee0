#include "skeleton/skeleton.h"

#include <cmath>

#include <Eigen/Geometry>

namespace at {

bool Skeleton::empty() const {
  for (double c : confidence)
    if (c > 0.0) return false;
  return true;
}

LandmarkSet landmarksOf(const Skeleton& s) {
  LandmarkSet set;
  for (int j = 0; j < s.size(); ++j) {
    if (!s.valid(j)) continue;
    const Landmark l = s.layout->landmarks[j];
    // Several joints may stand for one landmark (cmu-31's helper joints): the first wins.
    if (!set.has(l)) set.set(l, s.position[j], s.confidence[j]);
  }
  return set;
}

Skeleton skeletonFromLandmarks(LandmarkSet set, const JointLayout& layout) {
  deriveMissingLandmarks(set);
  Skeleton out(layout);
  for (int j = 0; j < layout.size(); ++j) {
    const int l = static_cast<int>(layout.landmarks[j]);
    out.position[j] = set.position[l];
    out.confidence[j] = set.confidence[l];
  }
  return out;
}

Skeleton convertLayout(const Skeleton& s, const JointLayout& to) {
  if (s.layout == &to) return s;
  return skeletonFromLandmarks(landmarksOf(s), to);
}

std::optional<Similarity> similarityBetween(const Skeleton& from, const Skeleton& to) {
  if (from.layout != to.layout || from.size() != to.size()) return std::nullopt;
  std::vector<int> shared;
  for (int j = 0; j < from.size(); ++j)
    if (from.valid(j) && to.valid(j)) shared.push_back(j);
  if (shared.size() < 4) return std::nullopt;
  Eigen::Matrix3Xd a(3, shared.size()), b(3, shared.size());
  for (std::size_t i = 0; i < shared.size(); ++i) a.col(i) = from.position[shared[i]], b.col(i) = to.position[shared[i]];
  // Degenerate (all joints in one point or on a line): no rotation can be told.
  const Eigen::Matrix3Xd centred = a.colwise() - a.rowwise().mean();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(centred * centred.transpose());
  if (svd.singularValues()(1) < 1e-8) return std::nullopt;
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, true);
  Similarity s;
  s.scale = m.block<3, 3>(0, 0).col(0).norm();
  if (!std::isfinite(s.scale) || s.scale <= 0) return std::nullopt;
  s.rotation = m.block<3, 3>(0, 0) / s.scale;
  s.translation = m.block<3, 1>(0, 3);
  return s;
}

}  // namespace at
