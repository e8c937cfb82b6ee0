#include "skeleton/landmark.h"

#include <algorithm>
#include <initializer_list>
#include <utility>
#include <vector>

namespace at {

namespace {
constexpr std::array<std::string_view, kLandmarkCount> kNames = {
    "pelvis", "l_hip", "r_hip", "spine_low", "spine_mid", "spine_high", "neck", "neck_mid", "head",
    "head_top", "nose", "l_eye", "r_eye", "l_eye_inner", "l_eye_outer", "r_eye_inner", "r_eye_outer",
    "l_ear", "r_ear", "mouth_l", "mouth_r", "l_collar", "r_collar", "l_shoulder", "r_shoulder",
    "l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_hand", "r_hand", "l_hand_tip", "r_hand_tip",
    "l_pinky", "r_pinky", "l_thumb", "r_thumb", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_heel",
    "r_heel", "l_foot", "r_foot", "l_big_toe", "r_big_toe", "l_small_toe", "r_small_toe"};

using L = Landmark;

// target = sum(weight * source). Rules run in order and only fill a missing target; several
// rules may name the same target, the first one whose sources exist wins. The fractions along
// pelvis->neck follow the SMPL rest skeleton (spine1/2/3 at 22/49/59 % of the pelvis-neck span).
struct Rule {
  Landmark target;
  std::vector<std::pair<Landmark, double>> terms;
};

const std::vector<Rule>& rules() {
  static const std::vector<Rule> r = {
      {L::Pelvis, {{L::LHip, 0.5}, {L::RHip, 0.5}}},
      {L::Neck, {{L::LShoulder, 0.5}, {L::RShoulder, 0.5}}},
      {L::SpineLow, {{L::Pelvis, 0.78}, {L::Neck, 0.22}}},
      {L::SpineMid, {{L::Pelvis, 0.51}, {L::Neck, 0.49}}},
      {L::SpineHigh, {{L::Pelvis, 0.41}, {L::Neck, 0.59}}},
      {L::LCollar, {{L::Neck, 0.6}, {L::LShoulder, 0.4}}},
      {L::RCollar, {{L::Neck, 0.6}, {L::RShoulder, 0.4}}},
      {L::Head, {{L::LEar, 0.5}, {L::REar, 0.5}}},
      {L::Head, {{L::Neck, 0.6}, {L::HeadTop, 0.4}}},
      {L::HeadTop, {{L::Neck, -1.5}, {L::Head, 2.5}}},
      {L::Nose, {{L::Neck, 0.45}, {L::HeadTop, 0.55}}},
      {L::NeckMid, {{L::Neck, 0.5}, {L::Head, 0.5}}},
      {L::LHand, {{L::LWrist, 0.4}, {L::LPinky, 0.3}, {L::LHandTip, 0.3}}},
      {L::RHand, {{L::RWrist, 0.4}, {L::RPinky, 0.3}, {L::RHandTip, 0.3}}},
      {L::LHand, {{L::LElbow, -0.3}, {L::LWrist, 1.3}}},
      {L::RHand, {{L::RElbow, -0.3}, {L::RWrist, 1.3}}},
      {L::LHandTip, {{L::LWrist, -1.0}, {L::LHand, 2.0}}},
      {L::RHandTip, {{L::RWrist, -1.0}, {L::RHand, 2.0}}},
      {L::LFoot, {{L::LAnkle, 0.3}, {L::LBigToe, 0.7}}},
      {L::RFoot, {{L::RAnkle, 0.3}, {L::RBigToe, 0.7}}},
      {L::LBigToe, {{L::LAnkle, -0.4}, {L::LFoot, 1.4}}},
      {L::RBigToe, {{L::RAnkle, -0.4}, {L::RFoot, 1.4}}},
  };
  return r;
}
}  // namespace

std::string_view landmarkName(Landmark l) { return kNames[static_cast<int>(l)]; }

void deriveMissingLandmarks(LandmarkSet& set) {
  for (const Rule& rule : rules()) {
    if (set.has(rule.target)) continue;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double c = 1.0;
    bool ok = true;
    for (const auto& [source, weight] : rule.terms) {
      if (!set.has(source)) {
        ok = false;
        break;
      }
      p += weight * set.at(source);
      c = std::min(c, set.confidence[static_cast<int>(source)]);
    }
    if (ok) set.set(rule.target, p, c);
  }
}

}  // namespace at
