// The frame the pose models look at. The detector sees 224x224 and the landmark model a 256x256
// crop, so a phone's 1080x1920 frame carries far more pixels than they use: converting it whole
// to RGB and cropping from it is most of a frame's cost outside the networks. The frame is
// brought to at most `longestSide` pixels along its longer side first, and what the models find
// is scaled back to the frame's pixels.
#pragma once

#include <opencv2/core.hpp>

#include "perception/blazepose.h"

namespace at {

// The analysis frame's size: the frame's own when its longer side is within `longestSide` (0: no
// limit); else the frame shrunk to it, keeping the aspect, both sides even (I420's chroma).
cv::Size analysisSize(cv::Size frame, int longestSide);

// Between the frame's pixels and the analysis frame's (pixel centres kept: x' = (x + 0.5) s - 0.5).
struct AnalysisScale {
  double sx = 1, sy = 1;  // analysis pixels per frame pixel
  cv::Size frame;
  static AnalysisScale between(cv::Size frame, cv::Size analysis);
  bool identity() const { return sx == 1 && sy == 1; }
  cv::Point2d toAnalysis(cv::Point2d frame) const;
  // Landmarks, region, auxiliary points and z (the pixel scale) into frame pixels; a mask is
  // resized to the frame.
  PoseLandmarks toFrame(PoseLandmarks p) const;
};

}  // namespace at
