#include "perception/analysis_frame.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace at {

cv::Size analysisSize(cv::Size frame, int longestSide) {
  const int longer = std::max(frame.width, frame.height);
  if (longestSide <= 0 || longer <= longestSide) return frame;
  const double s = static_cast<double>(longestSide) / longer;
  auto even = [](double v) { return std::max(2, 2 * static_cast<int>(std::lround(v / 2))); };
  return {even(frame.width * s), even(frame.height * s)};
}

AnalysisScale AnalysisScale::between(cv::Size frame, cv::Size analysis) {
  AnalysisScale s;
  s.frame = frame;
  s.sx = static_cast<double>(analysis.width) / frame.width;
  s.sy = static_cast<double>(analysis.height) / frame.height;
  return s;
}

cv::Point2d AnalysisScale::toAnalysis(cv::Point2d p) const { return {(p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5}; }

PoseLandmarks AnalysisScale::toFrame(PoseLandmarks p) const {
  if (identity()) return p;
  const double fx = 1 / sx, fy = 1 / sy, f = std::sqrt(fx * fy);
  auto back = [&](double& x, double& y) { x = (x + 0.5) * fx - 0.5, y = (y + 0.5) * fy - 0.5; };
  for (auto& q : p.image) {
    back(q.x(), q.y());
    q.z() *= f;
  }
  for (auto& q : p.alignment) back(q.x(), q.y());
  back(p.region.centre.x(), p.region.centre.y());
  p.region.size *= f;
  if (!p.mask.empty()) {
    cv::Mat m;
    cv::resize(p.mask, m, frame, 0, 0, cv::INTER_LINEAR);
    p.mask = m;
  }
  return p;
}

}  // namespace at
