#include "skeleton/foot_contact.h"

#include <algorithm>
#include <cmath>

namespace at {

std::array<LegJoints, 2> legJoints(const JointLayout& layout) {
  std::array<LegJoints, 2> legs;
  const auto children = layout.children();
  const Landmark knees[2] = {Landmark::LKnee, Landmark::RKnee};
  const Landmark ankles[2] = {Landmark::LAnkle, Landmark::RAnkle};
  for (int side = 0; side < 2; ++side) {
    LegJoints& leg = legs[side];
    const int knee = layout.indexOf(knees[side]);
    const int ankle = layout.indexOf(ankles[side]);
    if (knee < 0 || ankle < 0 || layout.parents[ankle] != knee || layout.parents[knee] < 0) continue;
    leg.hip = layout.parents[knee];
    leg.knee = knee;
    leg.ankle = ankle;
    std::vector<int> stack(children[ankle].begin(), children[ankle].end());
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      leg.foot.push_back(j);
      stack.insert(stack.end(), children[j].begin(), children[j].end());
    }
  }
  return legs;
}

FootContactDetector::FootContactDetector(const JointLayout& layout, double legLength, FootContactOptions options)
    : legs_(legJoints(layout)), legLength_(legLength > 0 ? legLength : 0.9), options_(options) {}

void FootContactDetector::reset() {
  haveFloor_ = false;
  havePrev_ = {false, false};
  state_ = {};
}

FootContacts FootContactDetector::update(const Skeleton& s, double dt) {
  std::array<double, 2> height = {0, 0};
  std::array<bool, 2> valid = {false, false};
  for (int side = 0; side < 2; ++side) {
    const LegJoints& leg = legs_[side];
    if (!leg.chain() || !s.valid(leg.ankle)) continue;
    // The ankle is what the lock holds, so its own height decides: the heel is down when the
    // ankle is near the lowest an ankle has been since the last reset (that is the floor level).
    const double h = s.position[leg.ankle].y();
    height[side] = h;
    valid[side] = true;
    floor_ = haveFloor_ ? std::min(floor_, h) : h;
    haveFloor_ = true;
  }
  const double hThreshold = options_.heightFraction * legLength_;
  const double vThreshold = options_.speedFraction * legLength_;
  for (int side = 0; side < 2; ++side) {
    if (!valid[side]) {
      state_.planted[side] = false;
      havePrev_[side] = false;
      continue;
    }
    const Eigen::Vector3d ankle = s.position[legs_[side].ankle];
    double speed = 0.0;
    if (havePrev_[side] && dt > 0) {
      Eigen::Vector3d d = ankle - prevAnkle_[side];
      d.y() = 0;
      speed = d.norm() / dt;
    }
    prevAnkle_[side] = ankle;
    const bool wasPlanted = state_.planted[side];
    const bool fresh = !havePrev_[side];
    havePrev_[side] = true;
    const double h = height[side] - floor_;
    // Hysteresis: a planted foot stays planted until clearly lifted or moving.
    const double scale = wasPlanted ? 1.5 : 1.0;
    state_.planted[side] = !fresh && h < hThreshold * scale && speed < vThreshold * scale;
  }
  return state_;
}

Eigen::Vector3d solveLegIk(Skeleton& s, const LegJoints& leg, const Eigen::Vector3d& target) {
  const Eigen::Vector3d hip = s.position[leg.hip], knee = s.position[leg.knee], ankle = s.position[leg.ankle];
  const double l1 = (knee - hip).norm(), l2 = (ankle - knee).norm();
  Eigen::Vector3d toTarget = target - hip;
  double d = toTarget.norm();
  if (l1 < 1e-9 || l2 < 1e-9 || d < 1e-9) return ankle;
  const Eigen::Vector3d u = toTarget / d;
  d = std::clamp(d, std::abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  // Bend direction: the current knee, made perpendicular to the hip->target line.
  Eigen::Vector3d v = (knee - hip) - (knee - hip).dot(u) * u;
  if (v.norm() < 1e-9) {
    v = (ankle - hip).cross(Eigen::Vector3d::UnitX()).cross(u);
    if (v.norm() < 1e-9) v = u.cross(Eigen::Vector3d::UnitZ());
  }
  v.normalize();
  const double cosA = std::clamp((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0);
  const double sinA = std::sqrt(std::max(0.0, 1 - cosA * cosA));
  const Eigen::Vector3d newKnee = hip + l1 * (cosA * u + sinA * v);
  const Eigen::Vector3d newAnkle = hip + d * u;
  const Eigen::Vector3d shift = newAnkle - ankle;
  s.position[leg.knee] = newKnee;
  s.position[leg.ankle] = newAnkle;
  for (int j : leg.foot) s.position[j] += shift;
  return newAnkle;
}

FootLock::FootLock(const JointLayout& layout, FootContactOptions options) : legs_(legJoints(layout)), options_(options) {}

void FootLock::reset() { state_ = {}; }

void FootLock::apply(Skeleton& s, const FootContacts& contacts, double dt) {
  const double step = 1.0 / std::max(1, options_.blendFrames);
  dt = std::isfinite(dt) ? std::clamp(dt, 0.0, 1.0) : 0.0;
  for (int side = 0; side < 2; ++side) {
    const LegJoints& leg = legs_[side];
    State& st = state_[side];
    if (!leg.chain() || !s.valid(leg.ankle) || !s.valid(leg.knee) || !s.valid(leg.hip)) {
      st = {};
      continue;
    }
    const Eigen::Vector3d ankle = s.position[leg.ankle];
    Eigen::Vector3d correction;
    if (contacts.planted[side]) {
      if (!st.planted) st.lockPosition = ankle + st.lastCorrection;  // where the foot landed (as shown)
      st.planted = true;
      st.releaseLeft = 0;
      st.weight = std::min(1.0, st.weight + step);
      // Blend from the fading correction of before towards the full lock.
      correction = st.weight * (st.lockPosition - ankle) + (1.0 - st.weight) * st.lastCorrection;
    } else {
      if (st.planted) {
        // Lifted: fade out, linearly over releaseSeconds, what the lock was correcting.
        st.releaseCorrection = st.lastCorrection;
        st.releaseLeft = options_.releaseSeconds;
      }
      st.planted = false;
      st.weight = 0.0;
      st.releaseLeft = std::max(0.0, st.releaseLeft - dt);
      correction = st.releaseCorrection * (options_.releaseSeconds > 0 ? st.releaseLeft / options_.releaseSeconds : 0.0);
    }
    if (correction.norm() < 1e-9) {
      st.lastCorrection = Eigen::Vector3d::Zero();
      continue;
    }
    Eigen::Vector3d reached = solveLegIk(s, leg, ankle + correction);
    if (options_.stretch && (ankle + correction - reached).norm() > 1e-9) {
      const Eigen::Vector3d rest = ankle + correction - reached;
      s.position[leg.ankle] += rest;
      for (int j : leg.foot) s.position[j] += rest;
      reached += rest;
    }
    st.lastCorrection = reached - ankle;
  }
}

}  // namespace at
