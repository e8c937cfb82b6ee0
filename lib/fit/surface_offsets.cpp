#include "fit/surface_offsets.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <opencv2/imgproc.hpp>

namespace at {

namespace {

struct PreparedMask {
  Camera camera;          // at the comparison size
  cv::Mat mask;           // CV_8U 0/255
  cv::Mat signedDistance; // CV_32F pixels: + outside the mask, - inside
  std::vector<cv::Point> boundary;
};

// The distance to the mask's edge, which lies half a pixel past its outermost pixels' centres.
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

// A skin vertex on the body's outline in one view, and how its normal moves it there.
struct RimVertex {
  int vertex;
  Eigen::Vector2d pixel;      // its projection
  Eigen::Vector2d direction;  // unit: where the normal moves the projection (outwards)
  double pixelsPerMetre;      // how far
};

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

// The uniform graph Laplacian of the skin's edges.
Eigen::SparseMatrix<double> skinLaplacian(const BodyModel& m) {
  std::vector<std::vector<int>> neighbours(m.skinVertices);
  for (const Eigen::Vector3i& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      neighbours[t[k]].push_back(t[(k + 1) % 3]);
      neighbours[t[k]].push_back(t[(k + 2) % 3]);
    }
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < m.skinVertices; ++i) {
    std::vector<int>& n = neighbours[i];
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
    entries.emplace_back(i, i, 1.0);
    for (int j : n) entries.emplace_back(i, j, -1.0 / n.size());
  }
  Eigen::SparseMatrix<double> L(m.skinVertices, m.skinVertices);
  L.setFromTriplets(entries.begin(), entries.end());
  return L;
}

}  // namespace

SurfaceOffsetFit fitSurfaceOffsets(const BodyModel& m, const std::vector<double>& shape,
                                   const std::vector<ShapeFitView>& views, const SurfaceOffsetOptions& o) {
  if (views.empty()) throw std::invalid_argument("fitSurfaceOffsets: no views");
  const int n = m.skinVertices;
  const Vertices plain = shapedVertices(m, shape);
  const JointPositions rest = regressJoints(m, plain);
  std::vector<PreparedMask> masks;
  for (const ShapeFitView& v : views) {
    if (v.mask.empty() || v.mask.cols != v.camera.width || v.mask.rows != v.camera.height)
      throw std::invalid_argument("fitSurfaceOffsets: a view's mask is not at its camera's size");
    PreparedMask p;
    const double s = static_cast<double>(o.silhouetteHeight) / v.camera.height;
    p.camera = resizedCamera(v.camera, std::max(1, static_cast<int>(std::lround(v.camera.width * s))), o.silhouetteHeight);
    cv::resize(v.mask, p.mask, cv::Size(p.camera.width, p.camera.height), 0, 0, cv::INTER_AREA);
    p.mask = p.mask > 127;
    p.signedDistance = signedDistanceTo(p.mask);
    p.boundary = boundaryOf(p.mask);
    masks.push_back(std::move(p));
  }
  // Bounds per vertex: thin at the feet and hands; the soles not below the bare body.
  std::vector<double> lower(n, -o.maxInward), upper(n, o.maxOutward);
  {
    const std::vector<Eigen::Vector3f> normals = skinNormals(m, plain);
    for (int i = 0; i < n; ++i) {
      const BodyPart part = m.parts[i];
      if (part == BodyPart::LFoot || part == BodyPart::RFoot || part == BodyPart::LHand || part == BodyPart::RHand) {
        lower[i] = -std::min(o.maxInward, o.extremityBound);
        upper[i] = std::min(o.maxOutward, o.extremityBound);
        if (normals[i].y() < -0.5 && (part == BodyPart::LFoot || part == BodyPart::RFoot)) upper[i] = 0;
      }
    }
  }
  const Eigen::SparseMatrix<double> L = skinLaplacian(m);
  const Eigen::SparseMatrix<double> smooth = o.smoothness * Eigen::SparseMatrix<double>(L.transpose() * L);
  std::vector<float> offsets(n, 0.0f);
  SurfaceOffsetFit out;
  const auto iouOf = [&](const std::vector<float>& d) {
    const Vertices shaped = withSurfaceOffsets(m, plain, d);
    double iou = 0;
    for (size_t v = 0; v < views.size(); ++v) {
      const PosedSkeleton posed = forwardKinematics(m, rest, views[v].pose, views[v].translation);
      const cv::Mat body = bodySilhouette(m, skin(m, shaped, rest, posed, views[v].pose), masks[v].camera);
      iou += static_cast<double>(cv::countNonZero(body & masks[v].mask)) / std::max(1, cv::countNonZero(body | masks[v].mask));
    }
    return iou / views.size();
  };
  out.iouBefore = iouOf(offsets);
  for (int round = 0; round < o.rounds; ++round) {
    // Per vertex, the offset each view wants (the mean of its matches there). Clothing is the
    // same in every view and a pose error is one view's, so a vertex takes the median of its
    // views, weighed by how many saw it.
    std::vector<std::vector<float>> byView(n);
    std::vector<double> viewSum(n, 0.0);
    std::vector<int> viewCount(n, 0), touched;
    int matches = 0;
    const Vertices shaped = withSurfaceOffsets(m, plain, offsets);
    for (size_t v = 0; v < views.size(); ++v) {
      const PreparedMask& p = masks[v];
      const PosedSkeleton posed = forwardKinematics(m, rest, views[v].pose, views[v].translation);
      const Vertices skinned = skin(m, shaped, rest, posed, views[v].pose);
      const cv::Mat body = bodySilhouette(m, skinned, p.camera);
      const std::vector<RimVertex> rim = rimVertices(m, skinned, p.camera, body);
      if (rim.empty()) continue;
      const auto match = [&](const RimVertex& r, double pixels) {
        const double metres = pixels / r.pixelsPerMetre, want = offsets[r.vertex] + metres;
        if (want > upper[r.vertex] + o.matchBeyond || want < lower[r.vertex] - o.matchBeyond) return;  // a pose error
        if (viewCount[r.vertex]++ == 0) touched.push_back(r.vertex);
        viewSum[r.vertex] += std::clamp(want, lower[r.vertex], upper[r.vertex]);
        ++matches;
      };
      // The body to the mask: out (or in) by the mask's signed distance at the rim, measured from
      // the body's own outline there (a vertex a little inside it is not the outline).
      const cv::Mat bodySigned = signedDistanceTo(body);
      for (const RimVertex& r : rim) {
        const double own = sampleBilinear(bodySigned, r.pixel.x(), r.pixel.y());
        if (std::abs(own) > 0.75) continue;
        match(r, own - sampleBilinear(p.signedDistance, r.pixel.x(), r.pixel.y()));
      }
      // The mask to the body: a mask boundary point outside the body, to the nearest rim vertex
      // that its normal moves towards it.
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
        match(*best, along);
      }
      for (int i : touched) {
        byView[i].push_back(static_cast<float>(viewSum[i] / viewCount[i]));
        viewSum[i] = 0, viewCount[i] = 0;
      }
      touched.clear();
    }
    out.matches = matches;
    if (matches == 0) break;
    Eigen::VectorXd weight = Eigen::VectorXd::Zero(n), wanted = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i) {
      std::vector<float>& w = byView[i];
      if (w.empty()) continue;
      std::sort(w.begin(), w.end());
      const size_t k = w.size();
      const double median = k % 2 ? w[k / 2] : 0.5 * (w[k / 2 - 1] + w[k / 2]);
      weight[i] = static_cast<double>(k);
      wanted[i] = k * median;
    }
    // (W + smoothness L'L + damping I) d = W wanted
    Eigen::SparseMatrix<double> A = smooth;
    for (int i = 0; i < n; ++i) A.coeffRef(i, i) += weight[i] + o.damping;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) throw std::runtime_error("fitSurfaceOffsets: the smoothness system is singular");
    const Eigen::VectorXd d = solver.solve(wanted);
    for (int i = 0; i < n; ++i) offsets[i] = static_cast<float>(std::clamp(d[i], lower[i], upper[i]));
  }
  out.iouAfter = iouOf(offsets);
  out.offsets = std::move(offsets);
  return out;
}

}  // namespace at
