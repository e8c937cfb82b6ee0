// A quick CPU picture of a posed body for people to look at (not the renderer): front and side
// orthographic views, triangles painted far to near, shaded by their facing and coloured by body
// part, so shape, pose, skinning and part labels can be checked by eye.
#pragma once

#include <opencv2/core.hpp>

#include "body/body_model.h"

namespace at {

cv::Mat drawBodyViews(const BodyModel& m, const Vertices& skinVertices, int height = 600);

}  // namespace at
