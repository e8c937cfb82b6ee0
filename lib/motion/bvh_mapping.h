// Which BVH joint is which landmark. BVH files from different tools name the same joint
// differently (LeftUpLeg / LeftHip / lThigh / upperleg01.L) and some names mean different joints
// in different families ("LeftShoulder" is the collar in MotionBuilder files, the shoulder in
// others). The mapping reads the side from the name, the body part from a word list with
// priorities, and resolves the rest by structure: knee below hip, spine points along the path
// from the pelvis to the neck, toe tips at End Sites.
#pragma once

#include <string>
#include <vector>

#include "motion/bvh.h"
#include "skeleton/landmark.h"

namespace at {

class BvhLandmarkMapping {
 public:
  // Throws InputError (naming the source) when the legs or the spine cannot be found.
  static BvhLandmarkMapping build(const BvhHierarchy& h, const std::string& source);

  // Landmarks of one frame from the FK positions (file units), scaled to metres.
  LandmarkSet landmarks(const std::vector<Eigen::Vector3d>& positions, double metresPerUnit) const;
  // The layout whose joint names the file uses exactly (our own BVH export), or nullptr.
  const JointLayout* exactLayout() const { return exactLayout_; }
  // The file's joints in exactLayout(), copied one to one (exactLayout() must be set).
  Skeleton exactSkeleton(const std::vector<Eigen::Vector3d>& positions, double metresPerUnit) const;
  // Which BVH joint each landmark came from, for debug output ("l_knee <- LeftLeg").
  std::string describe(const BvhHierarchy& h) const;

 private:
  struct Source {
    std::vector<int> path;   // one joint, or a polyline (pelvis -> neck) sampled at `fraction`
    double fraction = 0.0;
  };
  std::vector<std::pair<Landmark, Source>> sources_;
  const JointLayout* exactLayout_ = nullptr;
  std::vector<int> exactJoints_;
};

}  // namespace at
