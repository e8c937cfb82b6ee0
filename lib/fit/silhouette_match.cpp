#include "fit/silhouette_match.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace at {

PreparedMask prepareMask(const Camera& camera, const cv::Mat& mask, int height) {
  if (mask.empty() || mask.cols != camera.width || mask.rows != camera.height)
    throw std::invalid_argument("a view's mask is not at its camera's size");
  PreparedMask p;
  const double s = static_cast<double>(height) / camera.height;
  p.camera = resizedCamera(camera, std::max(1, static_cast<int>(std::lround(camera.width * s))), height);
  cv::resize(mask, p.mask, cv::Size(p.camera.width, p.camera.height), 0, 0, cv::INTER_AREA);
  p.mask = p.mask > 127;
  p.signedDistance = signedDistanceTo(p.mask);
  p.boundary = boundaryOf(p.mask);
  return p;
}

cv::Mat signedDistanceTo(const cv::Mat& mask) {
  cv::Mat outside, inside;
  cv::distanceTransform(mask == 0, outside, cv::DIST_L2, 3);
  cv::distanceTransform(mask != 0, inside, cv::DIST_L2, 3);
  cv::Mat d = outside - inside;
  cv::add(d, cv::Scalar(0.5), d, mask);
  cv::subtract(d, cv::Scalar(0.5), d, mask == 0);
  return d;
}

float sampleBilinear(const cv::Mat& f, double x, double y) {
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, f.cols - 2), y0 = std::clamp(static_cast<int>(std::floor(y)), 0, f.rows - 2);
  const double ax = std::clamp(x - x0, 0.0, 1.0), ay = std::clamp(y - y0, 0.0, 1.0);
  const float* r0 = f.ptr<float>(y0);
  const float* r1 = f.ptr<float>(y0 + 1);
  return static_cast<float>((1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]));
}

std::vector<cv::Point> boundaryOf(const cv::Mat& mask) {
  cv::Mat eroded;
  cv::erode(mask, eroded, cv::Mat());
  std::vector<cv::Point> points;
  cv::findNonZero(mask & ~eroded, points);
  return points;
}

std::vector<RimVertex> rimVertices(const BodyModel& m, const Vertices& skinned, const Camera& c, const cv::Mat& body) {
  const std::vector<Eigen::Vector3f> normals = skinNormals(m, skinned);
  const Eigen::Vector3d eye = c.centre();
  std::vector<RimVertex> rim;
  for (int i = 0; i < m.skinVertices; ++i) {
    const Eigen::Vector3d x = skinned.row(i).cast<double>().transpose();
    const Eigen::Vector3d n = normals[i].cast<double>();
    // Across the line of sight: the outline's vertices (a normal facing the camera moves the
    // outline little; its depth is what moves).
    if (std::abs(n.dot((x - eye).normalized())) > 0.35) continue;
    const Eigen::Vector3d p = c.toCamera(x);
    if (p.z() < 1e-2) continue;
    const double fx = c.K(0, 0), fy = c.K(1, 1);
    const Eigen::Vector2d pixel(fx * p.x() / p.z() + c.K(0, 2), fy * p.y() / p.z() + c.K(1, 2));
    const Eigen::Vector3d nc = c.R * n;
    const Eigen::Vector2d u(fx * (nc.x() - p.x() / p.z() * nc.z()) / p.z(), fy * (nc.y() - p.y() / p.z() * nc.z()) / p.z());
    const double length = u.norm();
    if (length < 1e-6) continue;
    const Eigen::Vector2d g = u / length;
    // On the outline: inside the body at the vertex, outside a step along the normal (this also
    // leaves out vertices hidden behind the body near its outline, whose normals point inwards).
    const auto at = [&](const Eigen::Vector2d& q) {
      const int qx = static_cast<int>(std::lround(q.x())), qy = static_cast<int>(std::lround(q.y()));
      return qx >= 0 && qy >= 0 && qx < body.cols && qy < body.rows && body.at<std::uint8_t>(qy, qx) != 0;
    };
    if (!at(pixel - 0.75 * g) || at(pixel + 2.0 * g)) continue;
    rim.push_back({i, pixel, g, length});
  }
  return rim;
}

std::vector<OutlineMatch> matchOutline(const PreparedMask& p, const cv::Mat& body, const std::vector<RimVertex>& rim) {
  std::vector<OutlineMatch> out;
  if (rim.empty()) return out;
  // The body to the mask: out (or in) by the mask's signed distance at the rim, measured from the
  // body's own outline there (a vertex a little inside it is not the outline).
  const cv::Mat bodySigned = signedDistanceTo(body);
  for (const RimVertex& r : rim) {
    const double own = sampleBilinear(bodySigned, r.pixel.x(), r.pixel.y());
    if (std::abs(own) > 0.75) continue;
    out.push_back({&r, own - sampleBilinear(p.signedDistance, r.pixel.x(), r.pixel.y())});
  }
  // The mask to the body: a mask boundary point outside the body, to the nearest rim vertex that
  // its normal moves towards it.
  cv::Mat bodyDistance;
  cv::distanceTransform(body == 0, bodyDistance, cv::DIST_L2, 3);
  for (const cv::Point& q : p.boundary) {
    if (bodyDistance.at<float>(q) < 1.5f) continue;  // the body's outline is here already
    const Eigen::Vector2d target(q.x, q.y);
    const RimVertex* best = nullptr;
    double bestDistance = 1e18;
    for (const RimVertex& r : rim) {
      const double d = (target - r.pixel).squaredNorm();
      if (d < bestDistance) bestDistance = d, best = &r;
    }
    const Eigen::Vector2d gap = target - best->pixel;
    const double along = gap.dot(best->direction);
    if (along <= 0 || along < 0.7 * gap.norm()) continue;  // not where its normal goes
    out.push_back({best, along});
  }
  return out;
}

double silhouetteIou(const cv::Mat& a, const cv::Mat& b) {
  return static_cast<double>(cv::countNonZero(a & b)) / std::max(1, cv::countNonZero(a | b));
}

}  // namespace at
