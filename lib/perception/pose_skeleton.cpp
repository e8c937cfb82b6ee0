#include "perception/pose_skeleton.h"

#include <algorithm>

#include "skeleton/layout.h"

namespace at {

const std::array<std::pair<int, int>, 35> kBlazePoseConnections = {{
    {0, 1}, {1, 2}, {2, 3}, {3, 7}, {0, 4}, {4, 5}, {5, 6}, {6, 8}, {9, 10},
    {11, 12}, {11, 13}, {13, 15}, {15, 17}, {15, 19}, {15, 21}, {17, 19},
    {12, 14}, {14, 16}, {16, 18}, {16, 20}, {16, 22}, {18, 20},
    {11, 23}, {12, 24}, {23, 24}, {23, 25}, {24, 26}, {25, 27}, {26, 28},
    {27, 29}, {28, 30}, {29, 31}, {30, 32}, {27, 31}, {28, 32}}};

Skeleton skeletonFromPose(const PoseLandmarks& pose, SkeletonSpace space, double minVisibility) {
  Skeleton s(jointLayout("blazepose-33"));
  if (!pose.found) return s;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    const Eigen::Vector3d& w = pose.world[i];
    s.position[i] = space == SkeletonSpace::World ? Eigen::Vector3d(w.x(), -w.y(), -w.z()) : pose.image[i];
    const double v = std::min(pose.visibility[i], pose.presence[i]);
    // In 3D the model places every joint, hidden ones too (a foot behind grass is still where a
    // foot would be): world joints stay known, with their visibility as a low confidence.
    s.confidence[i] = v >= minVisibility ? v : space == SkeletonSpace::World ? std::max(0.05, v) : 0.0;
  }
  return s;
}

Skeleton skeletonFromPose(const PoseLandmarks& pose, const std::array<Eigen::Vector3d, kBlazePoseLandmarks>& world,
                          double minVisibility) {
  Skeleton s = skeletonFromPose(pose, SkeletonSpace::World, minVisibility);
  if (!pose.found) return s;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) s.position[i] = world[i];
  return s;
}

}  // namespace at
