// Keeping a path inside an area: the area is a "slack" function of a floor point (> 0 inside,
// growing towards the middle); a step is taken whole while the slack is ample, and its part
// that leads out is shortened smoothly as the edge nears (a body walking at the edge of the
// picture slows to walking on the spot instead of leaving it). Streaming: no look-ahead.
#pragma once

#include <functional>

#include <Eigen/Core>

namespace at {

using FloorSlack = std::function<double(const Eigen::Vector2d&)>;

// Where a step `delta` from `from` ends, confined by `slack`; `margin`: the slack below which
// outward steps are shortened (in the slack's units).
Eigen::Vector2d confineStep(const FloorSlack& slack, const Eigen::Vector2d& from, const Eigen::Vector2d& delta,
                            double margin = 0.05);

// Where `at` moves, by at most `most` (metres), towards more room when its slack is below
// `margin`; unchanged when there is room enough.
Eigen::Vector2d recentre(const FloorSlack& slack, const Eigen::Vector2d& at, double most, double margin = 0.05);

}  // namespace at
