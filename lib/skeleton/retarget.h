// Skeleton retargeting, the paper's "Action Transfer" section: each source frame is split into
// bone lengths and directions (eq. 4-5) and rebuilt from the root with the target's bone lengths
// (eq. 6). The midpoint of the feet is the fixed point: it follows the source's trajectory scaled
// by the leg-length ratio, so strides fit the new body. Beyond the paper: planted feet are
// locked so they do not skate, and directions can be smoothed.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "skeleton/bones.h"
#include "skeleton/foot_contact.h"
#include "skeleton/skeleton.h"

namespace at {

enum class RetargetRoot { LeftFoot, Pelvis };

struct RetargetOptions {
  RetargetRoot root = RetargetRoot::LeftFoot;
  // Where the feet midpoint starts (x, z on the floor); none: where the source's started.
  std::optional<Eigen::Vector2d> startPoint;
  bool footLock = true;
  FootContactOptions contact;
  // 0 = off; up to 0.95: weight of the previous frame's bone direction (exponential smoothing).
  double smoothing = 0.0;
  // Where a joint has several children (the pelvis: hips and spine; the chest: neck and
  // collars), keep the target's angles between them and take only the group's orientation from
  // the source, so the result is a pose of the target's own skeleton (what a body model can
  // reach). Needs a target skeleton, not only lengths.
  bool targetBranches = false;
};

class Retargeter {
 public:
  // `target` gives the bones to use; its unknown bones take the source's length scaled by the
  // leg-length ratio.
  Retargeter(const BoneLengths& target, RetargetOptions options = {});
  // The target as a skeleton (its rest pose): lengths, and directions for targetBranches.
  Retargeter(const Skeleton& target, RetargetOptions options = {});

  // Directions of the target's rest skeleton, for targetBranches (the lengths stay as given).
  void setTargetDirections(const Skeleton& target);

  // Retargets the next frame of a stream (dt: seconds since the previous frame).
  Skeleton process(const Skeleton& source, double dt);
  // Forgets all temporal state (trajectory origin, contacts, locks, smoothing).
  void reset();

  // Contacts detected on the last processed frame (before the lock).
  const FootContacts& contacts() const { return contacts_; }
  double legRatio() const { return ratio_; }

 private:
  BoneLengths target_;
  BoneDirections targetDirections_;
  RetargetOptions options_;
  const JointLayout* layout_;
  int rootJoint_;
  int leftAnkle_, rightAnkle_;
  FootContactDetector detector_;
  FootLock lock_;
  FootContacts contacts_;
  // Temporal state.
  bool started_ = false;
  Eigen::Vector3d sourceStartMid_ = Eigen::Vector3d::Zero();
  double sourceLegSum_ = 0.0;
  int sourceLegCount_ = 0;
  double ratio_ = 1.0;
  std::vector<Eigen::Vector3d> lastDirections_;
  std::vector<bool> haveLastDirection_;
};

}  // namespace at
