// Draws what the pose estimator saw onto a video frame: the person mask as a tint, the bones
// and landmarks (left warm, right cool, as everywhere in actiontransfer's pictures), the region.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "perception/blazepose.h"

namespace at {

struct PoseOverlayStyle {
  double minVisibility = 0.5;
  bool mask = true;        // tint the person mask when the result has one
  bool region = false;     // outline the region the landmark model looked at
  bool bgr = false;        // the image's channel order
  int thickness = 0;       // 0: from the frame size
};

void drawPoseOverlay(cv::Mat& image, const PoseLandmarks& pose, const PoseOverlayStyle& style = {});
// Everybody tracked, each with their number over the head; the chosen person (identity
// `chosen`, 0: none) drawn as drawPoseOverlay does, with a marked number, the others thinner.
void drawPeopleOverlay(cv::Mat& image, const std::vector<PoseLandmarks>& people, int chosen,
                       const PoseOverlayStyle& style = {});

}  // namespace at
