// Foot contacts and the foot lock: which foot is planted (low and slow, thresholds relative to
// the body's leg length), and a two-bone leg IK that holds a planted ankle where it landed,
// blending in over a few frames and out over 0.2 s so the correction never jumps.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "skeleton/skeleton.h"

namespace at {

struct FootContactOptions {
  double heightFraction = 0.04;  // planted: the ankle within this * leg length of its floor level
  double speedFraction = 0.4;    // ... and slower than this * leg length per second
  int blendFrames = 4;           // frames over which the lock fades in
  // s over which a lifted foot's lock fades out. The foot goes from where it was held to where the
  // motion has it, often centimetres: over a count of frames it would jump twice as fast at 60 fps
  // as at 30 (over 4 frames, 13 cm in 0.05 s on Pose2Sim's cam01).
  double releaseSeconds = 0.2;
  // A lock the leg cannot reach (the hip moved further than thigh and shin): false, the ankle
  // stops where the stretched leg ends; true, the foot stays and the shin stretches (for
  // landmark streams, whose bone lengths retargeting does not use).
  bool stretch = false;
};

// Indices of one leg's joints in a layout (-1 where the layout lacks one).
struct LegJoints {
  int hip = -1, knee = -1, ankle = -1;
  std::vector<int> foot;  // ankle's descendants (toes, heel, foot)
  bool chain() const { return hip >= 0 && knee >= 0 && ankle >= 0; }
};
// Left (0) and right (1) legs of a layout; chain() is false when hip->knee->ankle is not a chain.
std::array<LegJoints, 2> legJoints(const JointLayout& layout);

struct FootContacts {
  std::array<bool, 2> planted = {false, false};  // left, right
};

class FootContactDetector {
 public:
  FootContactDetector(const JointLayout& layout, double legLength, FootContactOptions options = {});
  // Updates and returns the contacts for the next frame (dt seconds after the previous one).
  FootContacts update(const Skeleton& s, double dt);
  void reset();

 private:
  std::array<LegJoints, 2> legs_;
  double legLength_;
  FootContactOptions options_;
  bool haveFloor_ = false;
  double floor_ = 0.0;
  std::array<bool, 2> havePrev_ = {false, false};
  std::array<Eigen::Vector3d, 2> prevAnkle_;
  FootContacts state_;
};

// Holds planted feet still by moving the ankle back to where it was planted (two-bone IK on
// hip-knee-ankle, the foot joints follow rigidly): bone lengths are unchanged.
class FootLock {
 public:
  FootLock(const JointLayout& layout, FootContactOptions options = {});
  // `dt`: seconds since the previous frame.
  void apply(Skeleton& s, const FootContacts& contacts, double dt);
  void reset();

 private:
  std::array<LegJoints, 2> legs_;
  FootContactOptions options_;
  struct State {
    bool planted = false;
    Eigen::Vector3d lockPosition = Eigen::Vector3d::Zero();
    Eigen::Vector3d lastCorrection = Eigen::Vector3d::Zero();
    Eigen::Vector3d releaseCorrection = Eigen::Vector3d::Zero();
    double weight = 0.0;
    double releaseLeft = 0.0;  // s of the fade out still to come
  };
  std::array<State, 2> state_;
};

// Moves the ankle of `leg` to `target` keeping thigh and shin lengths, bending the knee in the
// plane it bends in now; foot joints move with the ankle. Returns where the ankle ended up.
Eigen::Vector3d solveLegIk(Skeleton& s, const LegJoints& leg, const Eigen::Vector3d& target);

}  // namespace at
