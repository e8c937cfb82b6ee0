#include "skeleton/skeleton.h"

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

}  // namespace at
