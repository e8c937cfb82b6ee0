#include "skeleton/trajectory.h"

#include <algorithm>

namespace at {

Eigen::Vector2d confineStep(const FloorSlack& slack, const Eigen::Vector2d& from, const Eigen::Vector2d& delta, double margin) {
  if (!slack || delta.squaredNorm() < 1e-16) return from + delta;
  const double here = slack(from);
  if (here >= margin && slack(from + delta) >= margin) return from + delta;
  // The slack's gradient (1 cm differences) says which way is out.
  const double h = 0.01;
  Eigen::Vector2d grad((slack(from + Eigen::Vector2d(h, 0)) - slack(from - Eigen::Vector2d(h, 0))) / (2 * h),
                       (slack(from + Eigen::Vector2d(0, h)) - slack(from - Eigen::Vector2d(0, h))) / (2 * h));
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
