#include "skeleton/trajectory.h"

#include <algorithm>

namespace at {

namespace {

Eigen::Vector2d gradient(const FloorSlack& slack, const Eigen::Vector2d& p) {  // 1 cm central differences
  const double h = 0.01;
  return Eigen::Vector2d((slack(p + Eigen::Vector2d(h, 0)) - slack(p - Eigen::Vector2d(h, 0))) / (2 * h),
                         (slack(p + Eigen::Vector2d(0, h)) - slack(p - Eigen::Vector2d(0, h))) / (2 * h));
}

}  // namespace

Eigen::Vector2d recentre(const FloorSlack& slack, const Eigen::Vector2d& at, double most, double margin) {
  if (!slack || most <= 0) return at;
  const double here = slack(at);
  if (here >= margin) return at;
  const Eigen::Vector2d g = gradient(slack, at);
  if (g.norm() < 1e-9) return at;
  // As far as the slack's slope says the margin is, but no further than `most`.
  const double distance = std::min(most, (margin - here) / g.norm());
  const Eigen::Vector2d to = at + distance * g.normalized();
  return slack(to) > here ? to : at;
}

Eigen::Vector2d confineStep(const FloorSlack& slack, const Eigen::Vector2d& from, const Eigen::Vector2d& delta, double margin) {
  if (!slack || delta.squaredNorm() < 1e-16) return from + delta;
  const double here = slack(from);
  if (here >= margin && slack(from + delta) >= margin) return from + delta;
  // The slack's gradient says which way is out.
  const Eigen::Vector2d grad = gradient(slack, from);
  Eigen::Vector2d step = delta;
  if (grad.norm() > 1e-12) {
    const Eigen::Vector2d in = grad.normalized();
    const double inward = step.dot(in);
    if (inward < 0) {  // the outward part, shortened by how little room is left
      const double keep = std::clamp(here / margin, 0.0, 1.0);
      step += (keep - 1.0) * inward * in;
    }
  }
  // Never end where there is less room than before when that is already short.
  const double floor = std::min(here, 0.0);
  for (int i = 0; i < 8 && slack(from + step) < floor; ++i) step *= 0.5;
  if (slack(from + step) < floor) step.setZero();
  return from + step;
}

}  // namespace at
