#include "fit/surface_offsets.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <opencv2/imgproc.hpp>

#include "fit/silhouette_match.h"

namespace at {

namespace {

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
    try {
      masks.push_back(prepareMask(v.camera, v.mask, o.silhouetteHeight));
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument("fitSurfaceOffsets: a view's mask is not at its camera's size");
    }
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
      iou += silhouetteIou(body, masks[v].mask);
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
      for (const OutlineMatch& q : matchOutline(p, body, rim)) match(*q.rim, q.pixels);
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
