#include "render/atlas.h"

#include <opencv2/imgproc.hpp>

namespace at {

std::array<std::uint8_t, 3> partColour(BodyPart p) {
  static const std::array<std::uint8_t, 3> c[] = {
      {240, 200, 180}, {220, 170, 150}, {170, 170, 170}, {230, 150, 60}, {60, 120, 230},  {240, 190, 110},
      {110, 170, 240}, {200, 110, 30}, {30, 80, 200},    {190, 130, 80}, {80, 110, 190},  {230, 200, 150},
      {150, 190, 230}, {140, 80, 40},  {40, 60, 140}};
  return c[static_cast<int>(p)];
}

BodyPart triangleBodyPart(const BodyModel& m, int triangle) {
  return m.parts[m.uvVertexSource[m.uvTriangles[triangle].z()]];
}

cv::Mat defaultPartAtlas(const BodyModel& m, int size, int checkerTexels) {
  cv::Mat atlas(size, size, CV_8UC4, cv::Scalar(128, 128, 128, 255));
  cv::Mat covered(size, size, CV_8U, cv::Scalar(0));
  for (int t = 0; t < static_cast<int>(m.uvTriangles.size()); ++t) {
    cv::Point corners[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2f& uv = m.uvs[m.uvTriangles[t][k]];
      corners[k] = cv::Point(cvRound(uv.x() * size * 16), cvRound((1.0f - uv.y()) * size * 16));
    }
    const auto c = partColour(triangleBodyPart(m, t));
    cv::fillConvexPoly(atlas, corners, 3, cv::Scalar(c[0], c[1], c[2], 255), cv::LINE_8, 4);
    cv::fillConvexPoly(covered, corners, 3, cv::Scalar(255), cv::LINE_8, 4);
  }
  // Grow each island a few texels so bilinear filtering and mipmaps at seams stay on its colour.
  for (int i = 0; i < 4; ++i) {
    cv::Mat grown, grownMask;
    cv::dilate(atlas, grown, cv::Mat());
    cv::dilate(covered, grownMask, cv::Mat());
    grown.copyTo(atlas, grownMask - covered);
    covered = grownMask;
  }
  for (int y = 0; y < size; ++y) {
    auto* row = atlas.ptr<cv::Vec4b>(y);
    for (int x = 0; x < size; ++x)
      if (((x / checkerTexels) + (y / checkerTexels)) % 2)
        for (int ch = 0; ch < 3; ++ch) row[x][ch] = static_cast<std::uint8_t>(row[x][ch] * 0.6);
  }
  return atlas;
}

}  // namespace at
