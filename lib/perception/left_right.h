// BlazePose now and then swaps a person's left and right (for a run of frames, both in the image
// and in the world landmarks): the body then faces away from where it faced a moment before,
// mirrored onto the same pixels. A body cannot turn half round between two frames: the guard
// keeps a left-right axis that follows the frames' no faster than a body turns, and labels each
// frame the way (as given, or swapped) whose axis is nearer it.
#pragma once

#include <Eigen/Core>

#include "perception/blazepose.h"

namespace at {

// Exchanges every left landmark with its right one (image, world, visibility, presence).
void swapLeftRight(PoseLandmarks& pose);

class LeftRightGuard {
 public:
  struct Settings {
    double maxTurnRate = 720.0;     // degrees per second a body turns at most (a quick pirouette)
    double forgetSeconds = 0.5;     // unseen this long, the person may have turned: start afresh
    double trustSeconds = 2.0;      // swapped back this long without a break, the first frames were the wrong ones
  };
  LeftRightGuard() : LeftRightGuard(Settings{}) {}
  explicit LeftRightGuard(Settings s) : settings_(s) {}
  // Relabels `pose` when its left and right are swapped against the recent frames; true if so.
  bool correct(PoseLandmarks& pose, double seconds);
  void reset() { have_ = swapping_ = false; }

 private:
  Settings settings_;
  bool have_ = false;
  Eigen::Vector3d across_ = Eigen::Vector3d::Zero();  // right-to-left of hips and shoulders, followed
  double lastSeen_ = 0;
  bool swapping_ = false;
  double swappingSince_ = 0;
};

// Exchanges the left leg's landmarks (knee, ankle, heel, foot tip) with the right's.
void swapLegs(PoseLandmarks& pose);

// BlazePose also swaps the feet alone where the legs pass or cross (a step, a swing past the
// standing foot): for a frame or a few, each foot's landmarks sit on the other foot. Feet move on
// from where they were: a frame whose feet are much nearer the last frame's exchanged than as
// given, by more than `minJump` of the body's size, has its legs put back. A swap that lasts
// longer than `trustSeconds` is taken as the truth.
class LegSwapGuard {
 public:
  struct Settings {
    double minJump = 0.04;        // of the person's box size: smaller moves are jitter
    // Of the box size: a swap that would put each knee this much farther from its own hip (summed)
    // than as given crosses the thighs, which a leg swap of the model's never needs.
    double maxThighCross = 0.05;
    double forgetSeconds = 0.2;   // unseen this long, the feet may be anywhere
    double trustSeconds = 1.0;
  };
  LegSwapGuard() : LegSwapGuard(Settings{}) {}
  explicit LegSwapGuard(Settings s) : settings_(s) {}
  bool correct(PoseLandmarks& pose, double seconds);  // true if the legs were put back
  void reset() { have_ = swapping_ = false; }

 private:
  Settings settings_;
  bool have_ = false, swapping_ = false;
  Eigen::Vector2d feet_[2];  // last frame's feet in the image (ankle, heel, toe mean)
  double lastSeen_ = 0, swappingSince_ = 0;
};

}  // namespace at
