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

}  // namespace at
