// Bone decomposition (the paper's eq. 4-6): a skeleton is bone lengths L and unit directions D
// along its kinematic tree; p_n = p_parent(n) + D_n L_n, rebuilt from any root joint.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "skeleton/skeleton.h"

namespace at {

// length[j] is the bone from parent(j) to j; the root's is 0. known[j] is false when the
// skeleton could not give that bone (a joint with confidence 0).
struct BoneLengths {
  const JointLayout* layout = nullptr;
  std::vector<double> length;
  std::vector<bool> known;

  // Lengths of both legs (hip-knee-ankle), averaged over the sides that are known; 0 if none.
  double legLength() const;
};

struct BoneDirections {
  std::vector<Eigen::Vector3d> direction;  // unit vector parent(j) -> j
  std::vector<bool> known;
};

BoneLengths measureBoneLengths(const Skeleton& s);
BoneDirections measureBoneDirections(const Skeleton& s);

// "left_knee=0.42,right_knee=0.42" -> lengths of the bones ending at those joints (metres).
// Bones not named stay unknown. Throws std::invalid_argument naming the bad entry.
BoneLengths parseBoneLengths(const std::string& text, const JointLayout& layout);

// Positions from directions and lengths, walking the tree outwards from `rootJoint` (which may
// be any joint: edges are walked backwards where needed) placed at `rootPosition`.
std::vector<Eigen::Vector3d> rebuildFromRoot(const JointLayout& layout, int rootJoint,
                                             const Eigen::Vector3d& rootPosition,
                                             const std::vector<Eigen::Vector3d>& directions,
                                             const std::vector<double>& lengths);

}  // namespace at
