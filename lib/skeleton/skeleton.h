// One frame of joints in a named layout: positions (world metres or image pixels) and a
// confidence per joint (0 = the source could not give this joint).
#pragma once

#include <optional>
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

// x -> scale * rotation * x + translation.
struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};
// The similarity that best maps one frame's joints onto another's of the same layout (Umeyama's
// least squares over the joints valid in both): how retargeting moved and scaled a body as a
// whole. Nothing with fewer than 4 shared joints or when they are degenerate.
std::optional<Similarity> similarityBetween(const Skeleton& from, const Skeleton& to);

}  // namespace at
