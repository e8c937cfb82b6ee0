// One frame of joints in a named layout: positions (world metres or image pixels) and a
// confidence per joint (0 = the source could not give this joint).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "skeleton/landmark.h"
#include "skeleton/layout.h"

namespace at {

enum class SkeletonSpace { World, Image };

struct Skeleton {
  const JointLayout* layout = nullptr;
  std::vector<Eigen::Vector3d> position;
  std::vector<double> confidence;

  Skeleton() = default;
  explicit Skeleton(const JointLayout& l)
      : layout(&l), position(l.joints.size(), Eigen::Vector3d::Zero()), confidence(l.joints.size(), 0.0) {}

  int size() const { return static_cast<int>(position.size()); }
  bool valid(int joint) const { return confidence[joint] > 0.0; }
  // True when no joint has confidence (a frame without a person).
  bool empty() const;
};

// A timed sequence of skeletons, as read from a motion file.
struct SkeletonSequence {
  const JointLayout* layout = nullptr;
  SkeletonSpace space = SkeletonSpace::World;
  double fps = 30.0;
  std::vector<Skeleton> frames;
  std::string description;  // what the reader decided (units, mapping, dropped frames)
};

LandmarkSet landmarksOf(const Skeleton& s);
// Joints of `layout` read from landmarks (after deriving missing ones).
Skeleton skeletonFromLandmarks(LandmarkSet set, const JointLayout& layout);
// Layout conversion through landmarks; returns a copy when the layout is the same.
Skeleton convertLayout(const Skeleton& s, const JointLayout& to);

}  // namespace at
