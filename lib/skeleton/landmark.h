// Anatomical landmarks: the common vocabulary every joint layout is mapped onto. A layout joint
// *is* one landmark; converting between layouts goes layout -> landmarks (+ derived ones) ->
// layout, so each layout needs one table instead of one per pair.
#pragma once

#include <array>
#include <string_view>

#include <Eigen/Core>

namespace at {

enum class Landmark : int {
  Pelvis, LHip, RHip, SpineLow, SpineMid, SpineHigh, Neck, NeckMid, Head, HeadTop, Nose,
  LEye, REye, LEyeInner, LEyeOuter, REyeInner, REyeOuter, LEar, REar, MouthL, MouthR,
  LCollar, RCollar, LShoulder, RShoulder, LElbow, RElbow, LWrist, RWrist,
  LHand, RHand, LHandTip, RHandTip, LPinky, RPinky, LThumb, RThumb,
  LKnee, RKnee, LAnkle, RAnkle, LHeel, RHeel, LFoot, RFoot, LBigToe, RBigToe,
  LSmallToe, RSmallToe,
  Count
};

constexpr int kLandmarkCount = static_cast<int>(Landmark::Count);

std::string_view landmarkName(Landmark l);

// Positions of all landmarks of one frame; confidence 0 means "not known".
struct LandmarkSet {
  std::array<Eigen::Vector3d, kLandmarkCount> position;
  std::array<double, kLandmarkCount> confidence;

  LandmarkSet() {
    position.fill(Eigen::Vector3d::Zero());
    confidence.fill(0.0);
  }
  bool has(Landmark l) const { return confidence[static_cast<int>(l)] > 0.0; }
  const Eigen::Vector3d& at(Landmark l) const { return position[static_cast<int>(l)]; }
  void set(Landmark l, const Eigen::Vector3d& p, double c) {
    position[static_cast<int>(l)] = p;
    confidence[static_cast<int>(l)] = c;
  }
};

// Fills landmarks a source could not give from those it did (pelvis = mean of the hips, neck =
// mean of the shoulders, spine points along pelvis-neck, ...). A derived landmark gets the lowest
// confidence of its sources; one whose sources are missing stays at confidence 0.
void deriveMissingLandmarks(LandmarkSet& set);

}  // namespace at
