#include "render/pose_overlay.h"

#include <opencv2/imgproc.hpp>

#include "perception/pose_skeleton.h"

namespace at {

namespace {
// Landmarks 1-3, 7, 9, 11, 13, ... are the left side in BlazePose's order.
bool isLeft(int i) { return i >= 11 ? i % 2 == 1 : (i >= 1 && i <= 3) || i == 7 || i == 9; }
bool isRight(int i) { return i >= 11 ? i % 2 == 0 : (i >= 4 && i <= 6) || i == 8 || i == 10; }
}  // namespace

void drawPoseOverlay(cv::Mat& image, const PoseLandmarks& pose, const PoseOverlayStyle& style) {
  if (!pose.found || image.empty()) return;
  auto colour = [&](int r, int g, int b) {
    return style.bgr ? cv::Scalar(b, g, r, 255) : cv::Scalar(r, g, b, 255);
  };
  const cv::Scalar left = colour(255, 150, 40), right = colour(40, 140, 255), centre = colour(240, 240, 240);
  if (style.mask && !pose.mask.empty() && pose.mask.size() == image.size()) {
    cv::Mat tint(image.size(), image.type(), colour(80, 255, 120));
    cv::Mat where = pose.mask > 0.5;
    cv::Mat blended;
    cv::addWeighted(image, 0.7, tint, 0.3, 0, blended);
    blended.copyTo(image, where);
  }
  const int t = style.thickness > 0 ? style.thickness : std::max(2, std::min(image.cols, image.rows) / 200);
  auto at2 = [&](int i) { return cv::Point2d(pose.image[i].x(), pose.image[i].y()); };
  auto seen = [&](int i) { return std::min(pose.visibility[i], pose.presence[i]) >= style.minVisibility; };
  for (const auto& [a, b] : kBlazePoseConnections) {
    if (!seen(a) || !seen(b)) continue;
    const cv::Scalar c = isLeft(a) && isLeft(b) ? left : isRight(a) && isRight(b) ? right : centre;
    cv::line(image, at2(a), at2(b), c, t, cv::LINE_AA);
  }
  for (int i = 0; i < kBlazePoseLandmarks; ++i)
    if (seen(i)) cv::circle(image, at2(i), t + 1, isLeft(i) ? left : isRight(i) ? right : centre, -1, cv::LINE_AA);
  if (style.region) {
    const cv::RotatedRect r(cv::Point2f(pose.region.centre.x(), pose.region.centre.y()),
                            cv::Size2f(pose.region.size, pose.region.size), pose.region.rotation * 180 / M_PI);
    cv::Point2f corners[4];
    r.points(corners);
    for (int k = 0; k < 4; ++k) cv::line(image, corners[k], corners[(k + 1) % 4], centre, 1, cv::LINE_AA);
  }
}

void drawPeopleOverlay(cv::Mat& image, const std::vector<PoseLandmarks>& people, int chosen, const PoseOverlayStyle& style) {
  const int t = style.thickness > 0 ? style.thickness : std::max(2, std::min(image.cols, image.rows) / 200);
  for (const PoseLandmarks& p : people) {
    PoseOverlayStyle own = style;
    if (p.person != chosen) own.mask = false, own.thickness = std::max(1, t / 2);
    drawPoseOverlay(image, p, own);
    // The number above the highest visible landmark.
    double top = 1e18, x = 0;
    for (int i = 0; i < kBlazePoseLandmarks; ++i)
      if (p.visibility[i] >= style.minVisibility && p.image[i].y() < top) top = p.image[i].y(), x = p.image[i].x();
    if (top > 1e17) continue;
    const std::string label = std::to_string(p.person) + (p.person == chosen ? "*" : "");
    const double scale = std::max(0.5, image.rows / 600.0);
    int baseline = 0;
    const cv::Size size = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, scale, 2, &baseline);
    const cv::Point origin(cvRound(x - size.width / 2.0), cvRound(top - 12 * scale));
    const cv::Scalar back = style.bgr ? cv::Scalar(30, 30, 30, 255) : cv::Scalar(30, 30, 30, 255);
    const cv::Scalar ink = p.person == chosen ? (style.bgr ? cv::Scalar(0, 230, 255, 255) : cv::Scalar(255, 230, 0, 255))
                                              : cv::Scalar(255, 255, 255, 255);
    cv::rectangle(image, origin + cv::Point(-4, baseline + 4), origin + cv::Point(size.width + 4, -size.height - 4), back, -1);
    cv::putText(image, label, origin, cv::FONT_HERSHEY_SIMPLEX, scale, ink, 2, cv::LINE_AA);
  }
}

}  // namespace at
