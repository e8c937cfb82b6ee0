#include "render/mesh_sheet.h"

#include <algorithm>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "render/atlas.h"

namespace at {

namespace {
cv::Scalar partBgr(BodyPart p) {
  const auto c = partColour(p);
  return cv::Scalar(c[2], c[1], c[0]);
}
}  // namespace

cv::Mat drawBodyViews(const BodyModel& m, const Vertices& v, int height) {
  const auto skin = v.topRows(m.skinVertices);
  const Eigen::Vector3f lo = skin.colwise().minCoeff(), hi = skin.colwise().maxCoeff();
  const float margin = 0.05f * (hi.y() - lo.y());
  const float scale = (height - 20) / (hi.y() - lo.y() + 2 * margin);
  const int viewWidth = static_cast<int>((std::max(hi.x() - lo.x(), hi.z() - lo.z()) + 2 * margin) * scale) + 20;
  cv::Mat img(height, 2 * viewWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const Eigen::Vector3f light = Eigen::Vector3f(0.3f, 0.5f, 1.0f).normalized();
  for (int view = 0; view < 2; ++view) {
    // view 0: looking along -Z (front, the body faces +Z); view 1: along -X (its left side).
    auto horizontal = [&](const Eigen::Vector3f& p) { return view == 0 ? p.x() : -p.z(); };
    auto depth = [&](const Eigen::Vector3f& p) { return view == 0 ? p.z() : p.x(); };
    const float center = view == 0 ? 0.5f * (lo.x() + hi.x()) : -0.5f * (lo.z() + hi.z());
    auto project = [&](const Eigen::Vector3f& p) {
      return cv::Point(static_cast<int>(view * viewWidth + viewWidth / 2 + (horizontal(p) - center) * scale),
                       static_cast<int>(10 + (hi.y() + margin - p.y()) * scale));
    };
    std::vector<int> order(m.triangles.size());
    std::iota(order.begin(), order.end(), 0);
    std::vector<float> z(m.triangles.size());
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      const auto& tri = m.triangles[t];
      z[t] = depth(skin.row(tri[0])) + depth(skin.row(tri[1])) + depth(skin.row(tri[2]));
    }
    std::sort(order.begin(), order.end(), [&](int a, int b) { return z[a] < z[b]; });
    const Eigen::Vector3f toViewer = view == 0 ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitX();
    for (int t : order) {
      const auto& tri = m.triangles[t];
      const Eigen::Vector3f a = skin.row(tri[0]), b = skin.row(tri[1]), c = skin.row(tri[2]);
      const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
      if (n.dot(toViewer) <= 0) continue;  // back faces
      const Eigen::Vector3f l = view == 0 ? light : Eigen::Vector3f(light.z(), light.y(), -light.x());
      const double shade = 0.35 + 0.65 * std::max(0.0f, n.dot(l));
      const cv::Point pts[3] = {project(a), project(b), project(c)};
      cv::fillConvexPoly(img, pts, 3, partBgr(m.parts[tri[0]]) * shade, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace at
