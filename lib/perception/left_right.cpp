#include "perception/left_right.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <utility>

namespace at {

namespace {
// BlazePose's left/right pairs: eyes (inner, centre, outer), ears, mouth, shoulders, elbows,
// wrists, pinkies, index fingers, thumbs, hips, knees, ankles, heels, foot tips.
constexpr std::pair<int, int> kPairs[] = {{1, 4},   {2, 5},   {3, 6},   {7, 8},   {9, 10},  {11, 12},
                                          {13, 14}, {15, 16}, {17, 18}, {19, 20}, {21, 22}, {23, 24},
                                          {25, 26}, {27, 28}, {29, 30}, {31, 32}};
constexpr int kLeftShoulder = 11, kRightShoulder = 12, kLeftHip = 23, kRightHip = 24;
}  // namespace

void swapLeftRight(PoseLandmarks& pose) {
  for (const auto& [l, r] : kPairs) {
    std::swap(pose.image[l], pose.image[r]);
    std::swap(pose.world[l], pose.world[r]);
    std::swap(pose.visibility[l], pose.visibility[r]);
    std::swap(pose.presence[l], pose.presence[r]);
  }
}

bool LeftRightGuard::correct(PoseLandmarks& pose, double seconds) {
  if (!pose.found) return false;
  if (have_ && seconds - lastSeen_ > settings_.forgetSeconds) have_ = swapping_ = false;
  // The world landmarks are metric and camera-aligned: their left-right axis turns as the body does.
  const Eigen::Vector3d across =
      pose.world[kLeftHip] - pose.world[kRightHip] + pose.world[kLeftShoulder] - pose.world[kRightShoulder];
  if (across.norm() < 1e-3) return false;
  Eigen::Vector3d now = across.normalized();
  bool swapped = false;
  if (have_ && now.dot(across_) < 0) {  // nearer the followed axis swapped than as given
    if (!swapping_) swapping_ = true, swappingSince_ = seconds;
    if (seconds - swappingSince_ <= settings_.trustSeconds) {
      swapLeftRight(pose);
      now = -now;
      swapped = true;
    } else {
      // What the model says has held too long to be a slip: the frames before were the wrong ones.
      swapping_ = false;
      across_ = now;
    }
  } else {
    swapping_ = false;
  }
  if (!have_) {
    across_ = now;
  } else {
    // Follow this frame's axis, but no faster than a body turns.
    const double angle = std::acos(std::clamp(now.dot(across_), -1.0, 1.0));
    const double most = settings_.maxTurnRate * M_PI / 180.0 * std::max(0.0, seconds - lastSeen_);
    if (angle <= most || angle < 1e-9) {
      across_ = now;
    } else {
      const Eigen::Vector3d axis = across_.cross(now).normalized();
      across_ = (Eigen::AngleAxisd(most, axis) * across_).normalized();
    }
  }
  have_ = true;
  lastSeen_ = seconds;
  return swapped;
}

void swapLegs(PoseLandmarks& pose) {
  for (int l : {25, 27, 29, 31}) {
    std::swap(pose.image[l], pose.image[l + 1]);
    std::swap(pose.world[l], pose.world[l + 1]);
    std::swap(pose.visibility[l], pose.visibility[l + 1]);
    std::swap(pose.presence[l], pose.presence[l + 1]);
  }
}

bool LegSwapGuard::correct(PoseLandmarks& pose, double seconds) {
  if (!pose.found) return false;
  auto footOf = [&](int side) {
    return Eigen::Vector2d(((pose.image[27 + side] + pose.image[29 + side] + pose.image[31 + side]) / 3).head<2>());
  };
  Eigen::Vector2d feet[2] = {footOf(0), footOf(1)};
  if (!feet[0].allFinite() || !feet[1].allFinite()) return false;
  bool swapped = false;
  if (have_ && seconds >= lastSeen_ && seconds - lastSeen_ <= settings_.forgetSeconds) {
    const double given = (feet[0] - feet_[0]).norm() + (feet[1] - feet_[1]).norm();
    const double exchanged = (feet[0] - feet_[1]).norm() + (feet[1] - feet_[0]).norm();
    // A swap that would cross the thighs (each knee farther from its own hip than from the other)
    // is the guard's own mistake carried on from one ambiguous frame, where the feet passed: the
    // model's legs stand.
    auto at = [&](int i) { return Eigen::Vector2d(pose.image[i].head<2>()); };
    const double thighs = (at(25) - at(23)).norm() + (at(26) - at(24)).norm();
    const double crossed = (at(26) - at(23)).norm() + (at(25) - at(24)).norm();
    const bool crosses = crossed - thighs > settings_.maxThighCross * pose.region.size;
    if (exchanged < 0.5 * given && given > settings_.minJump * pose.region.size && !crosses) {
      if (!swapping_) swapping_ = true, swappingSince_ = seconds;
      if (seconds - swappingSince_ <= settings_.trustSeconds) {
        swapLegs(pose);
        std::swap(feet[0], feet[1]);
        swapped = true;
      } else {
        swapping_ = false;  // held too long for a slip: the model's labels stand
      }
    } else if (!(exchanged < given) || crosses) {
      swapping_ = false;
    }
  } else {
    swapping_ = false;
  }
  feet_[0] = feet[0], feet_[1] = feet[1];
  have_ = true;
  lastSeen_ = seconds;
  return swapped;
}

}  // namespace at
