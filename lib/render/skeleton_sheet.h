// A picture of skeleton sequences, for people to look at: one strip per sequence, a side view
// (the main direction of travel left to right, up is up) with every n-th frame drawn where it is
// in the world and the ankles' path of every frame as dots, so skating feet show as smears and
// planted feet as tight clusters. All strips share one scale.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "skeleton/skeleton.h"

namespace at {

struct SheetOptions {
  int width = 1600;
  int stripHeight = 360;
  int figures = 12;  // figures drawn per strip
};

cv::Mat drawSkeletonSheet(const std::vector<SkeletonSequence>& sequences, const std::vector<std::string>& labels,
                          const SheetOptions& options = {});

}  // namespace at
