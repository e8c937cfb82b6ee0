#include "texture/uv_texture.h"

#include <atomic>

#include "render/atlas.h"

#include <algorithm>
#include <cstring>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

namespace at {

cv::Mat UvTexelMap::bodyMask() const {
  cv::Mat body(size, size, CV_8U);
  for (int i = 0; i < size * size; ++i) body.data[i] = triangle[i] >= 0 ? 255 : 0;
  return body;
}

int UvTexelMap::texels() const {
  return static_cast<int>(std::count_if(triangle.begin(), triangle.end(), [](int t) { return t >= 0; }));
}

namespace {

// Calls f(x, y, barycentric) for every pixel centre (x + 0.5, y + 0.5) inside triangle abc.
template <typename F>
void rasterize(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, int width, int height, F&& f) {
  const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (std::abs(area) < 1e-12) return;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d p(x + 0.5, y + 0.5);
      const double wa = ((b - p).x() * (c - p).y() - (b - p).y() * (c - p).x()) / area;
      const double wb = ((c - p).x() * (a - p).y() - (c - p).y() * (a - p).x()) / area;
      const double wc = 1.0 - wa - wb;
      if (wa < -1e-9 || wb < -1e-9 || wc < -1e-9) continue;
      f(x, y, Eigen::Vector3f(static_cast<float>(wa), static_cast<float>(wb), static_cast<float>(wc)));
    }
}

// The photo's colour at a sub-pixel position (pixel centres at integers; inside by a pixel).
cv::Vec3f bilinear(const cv::Mat& photo, const Eigen::Vector2d& p) {
  const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
  const float fx = static_cast<float>(p.x() - x), fy = static_cast<float>(p.y() - y);
  const cv::Vec3f* r0 = photo.ptr<cv::Vec3f>(y) + x;
  const cv::Vec3f* r1 = photo.ptr<cv::Vec3f>(y + 1) + x;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

Eigen::Vector3d skinPoint(const BodyModel& m, const Vertices& skin, int triangle, const Eigen::Vector3f& w) {
  const Eigen::Vector3i& t = m.uvTriangles[triangle];
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) p += w[k] * skin.row(m.uvVertexSource[t[k]]).transpose().cast<double>();
  return p;
}

}  // namespace

UvTexelMap buildUvTexelMap(const BodyModel& m, int size) {
  UvTexelMap map;
  map.size = size;
  map.triangle.assign(static_cast<size_t>(size) * size, -1);
  map.weights.assign(static_cast<size_t>(size) * size, Eigen::Vector3f::Zero());
  map.area.assign(static_cast<size_t>(size) * size, 0.0f);
  map.part.assign(static_cast<size_t>(size) * size, 255);
  map.point.assign(static_cast<size_t>(size) * size, Eigen::Vector3f::Zero());
  for (int t = 0; t < static_cast<int>(m.uvTriangles.size()); ++t) {
    Eigen::Vector2d corner[3];
    Eigen::Vector3f p[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2f& uv = m.uvs[m.uvTriangles[t][k]];
      corner[k] = Eigen::Vector2d(uv.x() * size, (1.0 - uv.y()) * size);
      p[k] = m.templateVertices.row(m.uvVertexSource[m.uvTriangles[t][k]]).transpose();
    }
    const double texels = 0.5 * std::abs((corner[1] - corner[0]).x() * (corner[2] - corner[0]).y() -
                                         (corner[1] - corner[0]).y() * (corner[2] - corner[0]).x());
    const float perTexel = texels > 0 ? static_cast<float>(0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm() / texels) : 0.0f;
    const std::uint8_t part = static_cast<std::uint8_t>(triangleBodyPart(m, t));
    rasterize(corner[0], corner[1], corner[2], size, size, [&](int x, int y, const Eigen::Vector3f& w) {
      map.triangle[static_cast<size_t>(y) * size + x] = t;
      map.weights[static_cast<size_t>(y) * size + x] = w;
      map.area[static_cast<size_t>(y) * size + x] = perTexel;
      map.part[static_cast<size_t>(y) * size + x] = part;
      map.point[static_cast<size_t>(y) * size + x] = w[0] * p[0] + w[1] * p[1] + w[2] * p[2];
    });
  }
  return map;
}

cv::Mat depthBuffer(const BodyModel& m, const Vertices& skin, const Camera& camera, cv::Mat* parts) {
  cv::Mat depth(camera.height, camera.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  if (parts) *parts = cv::Mat(camera.height, camera.width, CV_8U, cv::Scalar(255));
  std::vector<Eigen::Vector3d> projected(m.skinVertices);  // pixel x, y (centres at +0.5), camera z
  for (int i = 0; i < m.skinVertices; ++i) {
    const Eigen::Vector3d c = camera.toCamera(skin.row(i).transpose().cast<double>());
    const Eigen::Vector3d p = camera.K * c;
    projected[i] = Eigen::Vector3d(p.x() / p.z() + 0.5, p.y() / p.z() + 0.5, c.z());
  }
  for (size_t i = 0; i < m.triangles.size(); ++i) {
    const Eigen::Vector3i& t = m.triangles[i];
    const Eigen::Vector3d &a = projected[t[0]], &b = projected[t[1]], &c = projected[t[2]];
    if (a.z() <= 0 || b.z() <= 0 || c.z() <= 0) continue;
    const std::uint8_t part = parts ? static_cast<std::uint8_t>(triangleBodyPart(m, static_cast<int>(i))) : 0;
    rasterize(a.head<2>(), b.head<2>(), c.head<2>(), camera.width, camera.height, [&](int x, int y, const Eigen::Vector3f& w) {
      const float z = static_cast<float>(w[0] * a.z() + w[1] * b.z() + w[2] * c.z());
      float& d = depth.at<float>(y, x);
      if (z < d) {
        d = z;
        if (parts) parts->at<std::uint8_t>(y, x) = part;
      }
    });
  }
  return depth;
}

DepthEdges depthEdgeDistance(const cv::Mat& depth, const cv::Mat& parts) {
  cv::Mat notOutline(depth.size(), CV_8U, cv::Scalar(255)), notStep(depth.size(), CV_8U, cv::Scalar(255));
  const float inf = std::numeric_limits<float>::infinity();
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      if (d == inf) continue;
      if (x == 0 || y == 0 || x + 1 == depth.cols || y + 1 == depth.rows) {
        notOutline.at<std::uint8_t>(y, x) = 0;
        continue;
      }
      for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const float n = depth.at<float>(y + dy, x + dx);
        if (n == inf) notOutline.at<std::uint8_t>(y, x) = 0;
        else if (std::abs(n - d) > 0.04f && parts.at<std::uint8_t>(y + dy, x + dx) != parts.at<std::uint8_t>(y, x))
          notStep.at<std::uint8_t>(y, x) = 0;
      }
    }
  DepthEdges e;
  cv::distanceTransform(notOutline, e.outline, cv::DIST_L2, 3);
  cv::distanceTransform(notStep, e.partStep, cv::DIST_L2, 3);
  return e;
}

ViewSamples sampleView(const BodyModel& m, const UvTexelMap& map, const TextureView& view) {
  const int n = map.size;
  ViewSamples s{cv::Mat(n, n, CV_32FC3, cv::Scalar(0, 0, 0)), cv::Mat(n, n, CV_32F, cv::Scalar(0)), cv::Mat(n, n, CV_32F, cv::Scalar(0))};
  cv::Mat parts;
  const cv::Mat depth = depthBuffer(m, view.skin, view.camera, &parts);
  // Pixels near the person's outline mix body and background: keep away from it.
  cv::Mat usable;
  if (!view.personMask.empty()) cv::erode(view.personMask > 0, usable, cv::Mat(), cv::Point(-1, -1), 1);
  // The semantic rule: near the body's own outline and where one part passes in front of another
  // (a depth step between parts; not the nose over the cheek), a fit a few pixels off samples the
  // wrong thing (background, the other part).
  const DepthEdges edges = depthEdgeDistance(depth, parts);
  const cv::Rect body = cv::boundingRect(depth < std::numeric_limits<float>::infinity());
  const double margin = std::max(1.5, 0.004 * body.height);  // ~7 px on a 1920-px-high full-body photo
  const Eigen::Vector3d eye = view.camera.centre();
  cv::Mat photo;
  view.rgb.convertTo(photo, CV_32FC3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int t = map.triangle[static_cast<size_t>(y) * n + x];
      if (t < 0) continue;
      const Eigen::Vector3d p = skinPoint(m, view.skin, t, map.weights[static_cast<size_t>(y) * n + x]);
      const Eigen::Vector3i& tri = m.uvTriangles[t];
      const Eigen::Vector3d a = view.skin.row(m.uvVertexSource[tri[0]]).transpose().cast<double>();
      const Eigen::Vector3d b = view.skin.row(m.uvVertexSource[tri[1]]).transpose().cast<double>();
      const Eigen::Vector3d c = view.skin.row(m.uvVertexSource[tri[2]]).transpose().cast<double>();
      const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
      const double facing = normal.dot((eye - p).normalized());
      if (!(facing > 0.05)) continue;
      const Eigen::Vector3d cam = view.camera.toCamera(p);
      if (cam.z() <= 0) continue;
      const Eigen::Vector2d px = view.camera.project(p);
      const int ix = static_cast<int>(std::floor(px.x() + 0.5)), iy = static_cast<int>(std::floor(px.y() + 0.5));
      if (ix < 1 || iy < 1 || ix >= view.rgb.cols - 1 || iy >= view.rgb.rows - 1) continue;
      if (cam.z() > depth.at<float>(iy, ix) + 0.005 + 0.002 * cam.z()) continue;  // behind nearer skin
      if (!usable.empty() && !usable.at<std::uint8_t>(iy, ix)) continue;
      // Where one part covers another a sample is kept out; by the outline, where only a grazing
      // view may see the skin at all, it weighs less (the eroded person mask keeps the background out).
      const float step = edges.partStep.at<float>(iy, ix), outline = edges.outline.at<float>(iy, ix);
      if (step < margin) continue;
      s.colour.at<cv::Vec3f>(y, x) = bilinear(photo, px);
      s.weight.at<float>(y, x) = static_cast<float>(facing * facing * std::min(1.0, std::min(step, outline) / (3 * margin)));
      s.facing.at<float>(y, x) = static_cast<float>(facing);
    }
  return s;
}

std::vector<int> buildMirrorTexels(const BodyModel& m, const UvTexelMap& map) {
  // Mirror vertex of each skin vertex: the nearest vertex to (-x, y, z), on a coarse grid.
  const int n = m.skinVertices;
  const auto key = [](const Eigen::Vector3f& p) {
    return std::make_tuple(static_cast<int>(std::floor(p.x() / 0.01f)), static_cast<int>(std::floor(p.y() / 0.01f)),
                           static_cast<int>(std::floor(p.z() / 0.01f)));
  };
  std::map<std::tuple<int, int, int>, std::vector<int>> grid;
  for (int i = 0; i < n; ++i) grid[key(m.templateVertices.row(i).transpose())].push_back(i);
  std::vector<int> mirrorVertex(n, -1);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3f q = m.templateVertices.row(i).transpose();
    q.x() = -q.x();
    const auto [kx, ky, kz] = key(q);
    float best = 0.003f;  // within 3 mm
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid.find({kx + dx, ky + dy, kz + dz});
          if (it == grid.end()) continue;
          for (int j : it->second) {
            const float d = (m.templateVertices.row(j).transpose() - q).norm();
            if (d < best) best = d, mirrorVertex[i] = j;
          }
        }
  }
  // Render triangles by their skin vertices, to find each triangle's mirror image.
  std::map<std::array<int, 3>, int> bySkin;
  for (int t = 0; t < static_cast<int>(m.uvTriangles.size()); ++t) {
    std::array<int, 3> k{m.uvVertexSource[m.uvTriangles[t][0]], m.uvVertexSource[m.uvTriangles[t][1]],
                         m.uvVertexSource[m.uvTriangles[t][2]]};
    std::sort(k.begin(), k.end());
    bySkin[k] = t;
  }
  std::vector<int> triangleMirror(m.uvTriangles.size(), -1);
  for (int t = 0; t < static_cast<int>(m.uvTriangles.size()); ++t) {
    std::array<int, 3> k;
    bool ok = true;
    for (int c = 0; c < 3; ++c) ok &= (k[c] = mirrorVertex[m.uvVertexSource[m.uvTriangles[t][c]]]) >= 0;
    if (!ok) continue;
    std::sort(k.begin(), k.end());
    auto it = bySkin.find(k);
    if (it != bySkin.end()) triangleMirror[t] = it->second;
  }
  std::vector<int> mirror(map.triangle.size(), -1);
  for (size_t i = 0; i < map.triangle.size(); ++i) {
    const int t = map.triangle[i];
    if (t < 0 || triangleMirror[t] < 0) continue;
    const int u = triangleMirror[t];
    // The same barycentric weights, on the mirrored triangle's corners matched by mirrored vertex.
    Eigen::Vector2f uv = Eigen::Vector2f::Zero();
    for (int c = 0; c < 3; ++c) {
      const int mirrored = mirrorVertex[m.uvVertexSource[m.uvTriangles[t][c]]];
      for (int d = 0; d < 3; ++d)
        if (m.uvVertexSource[m.uvTriangles[u][d]] == mirrored) uv += map.weights[i][c] * m.uvs[m.uvTriangles[u][d]];
    }
    const int x = std::min(map.size - 1, std::max(0, static_cast<int>(uv.x() * map.size)));
    const int y = std::min(map.size - 1, std::max(0, static_cast<int>((1.0f - uv.y()) * map.size)));
    mirror[i] = y * map.size + x;
  }
  return mirror;
}

cv::Mat pullPushFill(const cv::Mat& rgb, const cv::Mat& known) {
  // Pull: premultiplied colour and weight averaged down a pyramid; push: every level's holes take
  // the coarser level's colour, up to the full size.
  std::vector<cv::Mat> colour(1), weight(1);
  rgb.convertTo(colour[0], CV_32FC3);
  known.convertTo(weight[0], CV_32F, 1.0 / 255);
  cv::Mat w3;
  cv::merge(std::vector<cv::Mat>{weight[0], weight[0], weight[0]}, w3);
  colour[0] = colour[0].mul(w3);
  while (colour.back().cols > 1 && colour.back().rows > 1) {
    const cv::Size half((colour.back().cols + 1) / 2, (colour.back().rows + 1) / 2);
    cv::Mat c, w;
    cv::resize(colour.back(), c, half, 0, 0, cv::INTER_AREA);
    cv::resize(weight.back(), w, half, 0, 0, cv::INTER_AREA);
    colour.push_back(c);
    weight.push_back(w);
  }
  cv::Mat result;
  for (int l = static_cast<int>(colour.size()) - 1; l >= 0; --l) {
    cv::Mat level(colour[l].size(), CV_32FC3, cv::Scalar(0, 0, 0));
    cv::Mat up;
    if (!result.empty()) cv::resize(result, up, colour[l].size(), 0, 0, cv::INTER_LINEAR);
    for (int y = 0; y < level.rows; ++y)
      for (int x = 0; x < level.cols; ++x) {
        const float w = weight[l].at<float>(y, x);
        const cv::Vec3f own = w > 1e-6f ? colour[l].at<cv::Vec3f>(y, x) / w : cv::Vec3f(128, 128, 128);
        // Partly known texels (coarse levels) blend their own mean with the coarser fill.
        const float a = up.empty() ? 1.0f : std::min(1.0f, w);
        level.at<cv::Vec3f>(y, x) = up.empty() ? own : a * own + (1 - a) * up.at<cv::Vec3f>(y, x);
      }
    result = level;
  }
  cv::Mat out;
  result.convertTo(out, CV_8UC3);
  rgb.copyTo(out, known);
  return out;
}

namespace {

// The part a part hangs from, towards the torso (the torso: itself).
BodyPart partItHangsFrom(BodyPart p) {
  switch (p) {
    case BodyPart::Head: return BodyPart::Neck;
    case BodyPart::LUpperArm: case BodyPart::RUpperArm: case BodyPart::Neck:
    case BodyPart::LThigh: case BodyPart::RThigh: return BodyPart::Torso;
    case BodyPart::LLowerArm: return BodyPart::LUpperArm;
    case BodyPart::RLowerArm: return BodyPart::RUpperArm;
    case BodyPart::LHand: return BodyPart::LLowerArm;
    case BodyPart::RHand: return BodyPart::RLowerArm;
    case BodyPart::LShin: return BodyPart::LThigh;
    case BodyPart::RShin: return BodyPart::RThigh;
    case BodyPart::LFoot: return BodyPart::LShin;
    case BodyPart::RFoot: return BodyPart::RShin;
    default: return BodyPart::Torso;
  }
}

}  // namespace

cv::Mat fillByPart(const cv::Mat& rgb, const cv::Mat& known, const cv::Mat& fill, const UvTexelMap& map) {
  constexpr int kParts = static_cast<int>(BodyPart::Count);
  const int n = map.size;
  CV_Assert(rgb.type() == CV_8UC3 && rgb.rows == n && rgb.cols == n && known.size() == rgb.size() && fill.size() == rgb.size());
  cv::Mat out = rgb.clone();
  cv::Mat unfilled = fill & ~known;  // what no part's own colours reach gets the whole-atlas fill
  // Each texel (the margins around the islands too) goes with the nearest body texel's island.
  cv::Mat label(n, n, CV_8U);
  std::memcpy(label.data, map.part.data(), map.part.size());
  cv::Mat nearest, labels;
  cv::distanceTransform(label == 255, nearest, labels, cv::DIST_L2, 3, cv::DIST_LABEL_PIXEL);
  std::vector<int> labelTexel(static_cast<size_t>(n) * n + 1, -1), nearestTexel(static_cast<size_t>(n) * n);
  for (int i = 0; i < n * n; ++i)
    if (label.data[i] != 255) labelTexel[labels.ptr<int>()[i]] = i;
  for (int i = 0; i < n * n; ++i) nearestTexel[i] = labelTexel[labels.ptr<int>()[i]];
  std::array<int, kParts> texels{}, seen{};
  for (int i = 0; i < n * n; ++i)
    if (label.data[i] < kParts) ++texels[label.data[i]], seen[label.data[i]] += known.data[i] ? 1 : 0;
  const auto enough = [&](int p) { return texels[p] > 0 && seen[p] >= kPartFillKnown * texels[p]; };
  for (int p = 0; p < kParts; ++p) {
    if (!texels[p]) continue;
    int source = p;  // whose known colours fill this part's islands that know too few of their own
    while (!enough(source) && source != static_cast<int>(BodyPart::Torso))
      source = static_cast<int>(partItHangsFrom(static_cast<BodyPart>(source)));
    if (!enough(source)) continue;  // nothing of the chain seen: the fill from everything stays
    std::vector<int> sourceKnown;
    for (int i = 0; i < n * n; ++i)
      if (label.data[i] == source && known.data[i]) sourceKnown.push_back(i);
    cv::Mat island;
    const int islands = cv::connectedComponents(label == p, island, 8, CV_32S);
    std::vector<std::vector<int>> targets(islands), own(islands), members(islands);
    for (int i = 0; i < n * n; ++i) {
      const int t = nearestTexel[i];
      if (t < 0 || label.data[t] != p) continue;
      const int c = island.ptr<int>()[t];
      if (label.data[i] == p) {
        members[c].push_back(i);
        if (known.data[i]) own[c].push_back(i);
      }
      if (fill.data[i] && !known.data[i]) targets[c].push_back(i);
    }
    for (int c = 1; c < islands; ++c) {
      if (targets[c].empty()) continue;
      if (own[c].size() >= kPartFillKnown * members[c].size() && !own[c].empty()) {
        // The island's own known texels, pulled and pushed over its box.
        cv::Rect box;
        for (int i : members[c]) box |= cv::Rect(i % n, i / n, 1, 1);
        for (int i : targets[c]) box |= cv::Rect(i % n, i / n, 1, 1);
        cv::Mat from(box.size(), CV_8U, cv::Scalar(0));
        for (int i : own[c]) from.at<std::uint8_t>(i / n - box.y, i % n - box.x) = 255;
        const cv::Mat filled = pullPushFill(rgb(box), from);
        for (int i : targets[c]) {
          out.at<cv::Vec3b>(i / n, i % n) = filled.at<cv::Vec3b>(i / n - box.y, i % n - box.x);
          unfilled.data[i] = 0;
        }
        continue;
      }
      // An island that saw (almost) nothing of itself, an ear or the inside of the mouth: one
      // colour, the mean of the known skin nearest to it on the body (in the rest pose).
      cv::Vec3f sum(0, 0, 0);
      int count = 0;
      const size_t step = std::max<size_t>(1, members[c].size() / 64);
      for (size_t k = 0; k < members[c].size(); k += step) {
        const Eigen::Vector3f& q = map.point[members[c][k]];
        float best = std::numeric_limits<float>::infinity();
        int at = -1;
        for (int j : sourceKnown) {
          const float d = (map.point[j] - q).squaredNorm();
          if (d < best) best = d, at = j;
        }
        if (at >= 0) sum += cv::Vec3f(rgb.at<cv::Vec3b>(at / n, at % n)), ++count;
      }
      if (!count) continue;
      const cv::Vec3f mean = sum / static_cast<float>(count);
      const cv::Vec3b colour(cv::saturate_cast<std::uint8_t>(mean[0]), cv::saturate_cast<std::uint8_t>(mean[1]),
                             cv::saturate_cast<std::uint8_t>(mean[2]));
      for (int i : targets[c]) out.at<cv::Vec3b>(i / n, i % n) = colour, unfilled.data[i] = 0;
    }
  }
  if (cv::countNonZero(unfilled)) pullPushFill(rgb, known).copyTo(out, unfilled);
  return out;
}

namespace {

// The log ratio most texels of two views agree on: the peak of their histogram, refined by the
// mean around it. Where a fit is a few pixels off, a texel pairs skin with shorts or the room and
// its ratio is anything; the texels that pair like with like share one ratio, the cameras'. A
// median is pulled by the first kind when they lean one way; the peak is not.
double commonLogRatio(const std::vector<float>& logRatio) {
  constexpr int kBins = 70;
  const double range = std::log(2.0), width = 2 * range / kBins;
  std::array<double, kBins> count{};
  for (float r : logRatio) {
    const int b = static_cast<int>(std::floor((r + range) / width));
    if (b >= 0 && b < kBins) count[b] += 1;
  }
  int peak = 0;
  double best = -1;
  for (int b = 0; b < kBins; ++b) {
    const double smoothed = 2 * count[b] + (b > 0 ? count[b - 1] : 0) + (b + 1 < kBins ? count[b + 1] : 0);
    if (smoothed > best) best = smoothed, peak = b;
  }
  const double low = -range + (peak - 1) * width, high = -range + (peak + 2) * width;
  double sum = 0;
  int n = 0;
  for (float r : logRatio)
    if (r >= low && r < high) sum += r, ++n;
  return n ? sum / n : 0.0;
}

}  // namespace

std::vector<cv::Vec3f> balanceViewColours(std::vector<ViewSamples>& views) {
  const int count = static_cast<int>(views.size());
  std::vector<cv::Vec3f> gains(count, cv::Vec3f(1, 1, 1));
  if (count < 2) return gains;
  // Texels both views see squarely enough, and bright enough that a ratio means something.
  constexpr float kMinWeight = 0.2f, kMinLevel = 12.0f;
  // Fewer shared texels than 400 of a 1024-texel atlas say nothing about two views (a sliver of
  // skin at the edge of both, where a few pixels of misfit give any ratio); a larger atlas has
  // more texels on the same sliver.
  constexpr int kMinShared = 400;
  const int minShared = static_cast<int>(
      kMinShared * std::max(1.0, static_cast<double>(views[0].weight.total()) / (1024.0 * 1024.0)));
  const double logBound = std::log(kMaxViewGain);
  // Per channel: the normal equations of sum over pairs w_uv (x_u - x_v - d_uv)^2, x the log gains,
  // plus a small pull of every x to 0 (a view tied to no other keeps gain 1) and the mean at 0.
  std::array<Eigen::MatrixXd, 3> normal;
  std::array<Eigen::VectorXd, 3> rhs;
  for (int c = 0; c < 3; ++c) {
    normal[c] = Eigen::MatrixXd::Identity(count, count) * 1e-3 + Eigen::MatrixXd::Constant(count, count, 1.0 / count);
    rhs[c] = Eigen::VectorXd::Zero(count);
  }
  std::array<std::vector<float>, 3> logRatio;
  bool anyPair = false;
  for (int u = 0; u < count; ++u)
    for (int v = u + 1; v < count; ++v) {
      for (auto& r : logRatio) r.clear();
      const cv::Mat& wu = views[u].weight;
      const cv::Mat& wv = views[v].weight;
      for (int y = 0; y < wu.rows; ++y)
        for (int x = 0; x < wu.cols; ++x) {
          if (wu.at<float>(y, x) < kMinWeight || wv.at<float>(y, x) < kMinWeight) continue;
          const cv::Vec3f a = views[u].colour.at<cv::Vec3f>(y, x), b = views[v].colour.at<cv::Vec3f>(y, x);
          if (std::min({a[0], a[1], a[2], b[0], b[1], b[2]}) < kMinLevel) continue;
          for (int c = 0; c < 3; ++c) logRatio[c].push_back(std::log(b[c] / a[c]));
        }
      const int shared = static_cast<int>(logRatio[0].size());
      if (shared < minShared) continue;
      anyPair = true;
      // Weighed by the square root of the shared area, so that one large overlap does not decide alone.
      const double w = std::sqrt(static_cast<double>(shared));
      for (int c = 0; c < 3; ++c) {
        const double d = commonLogRatio(logRatio[c]);  // log(colour_v / colour_u): x_v - x_u should undo it
        normal[c](u, u) += w, normal[c](v, v) += w, normal[c](u, v) -= w, normal[c](v, u) -= w;
        rhs[c](u) += w * d, rhs[c](v) -= w * d;
      }
    }
  if (!anyPair) return gains;
  for (int c = 0; c < 3; ++c) {
    const Eigen::VectorXd x = normal[c].ldlt().solve(rhs[c]);
    for (int k = 0; k < count; ++k) gains[k][c] = static_cast<float>(std::exp(std::clamp(x(k), -logBound, logBound)));
  }
  for (int k = 0; k < count; ++k) {
    cv::Mat& colour = views[k].colour;
    colour.forEach<cv::Vec3f>([&](cv::Vec3f& p, const int*) {
      for (int c = 0; c < 3; ++c) p[c] = std::min(255.0f, p[c] * gains[k][c]);
    });
  }
  return gains;
}

FusedTexture fuseViews(const UvTexelMap& map, const std::vector<ViewSamples>& views, const std::vector<int>& mirror,
                       bool inpaint) {
  const int n = map.size;
  FusedTexture f;
  cv::Mat best(n, n, CV_32F, cv::Scalar(0));
  for (const auto& v : views) best = cv::max(best, v.weight);
  f.atlas = cv::Mat(n, n, CV_8UC3, cv::Scalar(128, 128, 128));
  f.seen = cv::Mat(n, n, CV_8U, cv::Scalar(0));
  const cv::Mat body = map.bodyMask();
  // Per texel, the views weighing at least half the best one's. Of those, the weighted median
  // (by brightness) and the views whose colour agrees with it are averaged: one view whose fit is
  // off by a few pixels (an edge of the shorts, the background at the outline) is outvoted rather
  // than averaged in, so no edge is doubled; of two that disagree, the better-facing one is kept.
  std::atomic<int> seenTexels{0};
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& rows) {
    struct Sample {
      cv::Vec3f colour;
      float weight, luma;
    };
    std::vector<Sample> s;
    int seenHere = 0;
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < n; ++x) {
        const float top = best.at<float>(y, x);
        if (top <= 0) continue;
        s.clear();
        float total = 0;
        for (const auto& v : views) {
          const float w = v.weight.at<float>(y, x);
          if (w <= 0 || w < 0.5f * top) continue;
          const cv::Vec3f c = v.colour.at<cv::Vec3f>(y, x);
          s.push_back({c, w, 0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2]});
          total += w;
        }
        if (s.empty()) continue;
        std::sort(s.begin(), s.end(), [](const Sample& a, const Sample& b) { return a.luma < b.luma; });
        size_t median = 0;
        for (float acc = 0; median < s.size(); ++median)
          if ((acc += s[median].weight) >= 0.5f * total) break;
        median = std::min(median, s.size() - 1);
        if (s.size() == 2) median = s[0].weight >= s[1].weight ? 0 : 1;  // of two, the better-facing
        const cv::Vec3f m = s[median].colour;
        cv::Vec3f sum(0, 0, 0);
        float weight = 0;
        for (const Sample& a : s) {
          const cv::Vec3f d = a.colour - m;
          if (std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])}) > kFuseAgreement) continue;
          sum += a.weight * a.colour;
          weight += a.weight;
        }
        const cv::Vec3f c = sum / weight;
        f.atlas.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<std::uint8_t>(c[0]), cv::saturate_cast<std::uint8_t>(c[1]),
                                                cv::saturate_cast<std::uint8_t>(c[2]));
        f.seen.at<std::uint8_t>(y, x) = 255;
        ++seenHere;
      }
    seenTexels += seenHere;
  });
  const int seen = seenTexels;
  const int texels = cv::countNonZero(body);
  f.coverage = texels ? static_cast<double>(seen) / texels : 0;
  // The paper's strong fill: a texel nobody saw takes its mirror's colour when that was seen.
  f.mirrored = cv::Mat(n, n, CV_8U, cv::Scalar(0));
  int mirrored = 0;
  if (!mirror.empty())
    for (int i = 0; i < n * n; ++i) {
      const int j = mirror[i];
      if (j < 0 || f.seen.data[i] || !f.seen.data[j]) continue;
      f.atlas.at<cv::Vec3b>(i / n, i % n) = f.atlas.at<cv::Vec3b>(j / n, j % n);
      f.mirrored.data[i] = 255;
      ++mirrored;
    }
  f.mirroredCoverage = texels ? static_cast<double>(seen + mirrored) / texels : 0;
  double area = 0, seenArea = 0, mirroredArea = 0;
  for (int i = 0; i < n * n; ++i) {
    area += map.area[i];
    if (f.seen.data[i]) seenArea += map.area[i];
    if (f.mirrored.data[i]) mirroredArea += map.area[i];
  }
  f.areaCoverage = area > 0 ? seenArea / area : 0;
  f.mirroredAreaCoverage = area > 0 ? (seenArea + mirroredArea) / area : 0;
  if (inpaint && seen > 0) {
    // What nobody saw, and a margin around the islands (for filtering across seams), filled from
    // the known texels only (pull-push over a pyramid): large unseen regions take their seen
    // surroundings' colours instead of the atlas background's grey, as inpainting would give.
    cv::Mat grown;
    cv::dilate(body, grown, cv::Mat(), cv::Point(-1, -1), 3);
    const cv::Mat known = f.seen | f.mirrored;
    if (map.part.empty()) pullPushFill(f.atlas, known).copyTo(f.atlas, grown & ~known);
    else f.atlas = fillByPart(f.atlas, known, grown, map);
  }
  return f;
}

cv::Mat viewAppearance(const ViewSamples& view, const cv::Mat& fusedAtlas) {
  CV_Assert(view.colour.size() == fusedAtlas.size() && fusedAtlas.type() == CV_8UC3 &&
            view.facing.size() == fusedAtlas.size());
  cv::Mat rgba(view.colour.size(), CV_8UC4, cv::Scalar::all(0));
  for (int y = 0; y < rgba.rows; ++y) {
    const cv::Vec3f* colour = view.colour.ptr<cv::Vec3f>(y);
    const float* weight = view.weight.ptr<float>(y);
    const float* facing = view.facing.ptr<float>(y);
    const cv::Vec3b* fused = fusedAtlas.ptr<cv::Vec3b>(y);
    cv::Vec4b* out = rgba.ptr<cv::Vec4b>(y);
    for (int x = 0; x < rgba.cols; ++x) {
      if (!(weight[x] > 0)) continue;
      float apart = 0;
      for (int c = 0; c < 3; ++c) apart = std::max(apart, std::abs(colour[x][c] - fused[x][c]));
      const float agreement = std::clamp((3 * kFuseAgreement - apart) / kFuseAgreement, 0.0f, 1.0f);
      // The fusion's weight less its facing term: seen from its own direction a grazing sample
      // is as the photo showed it; only the most grazing (under 30 degrees) weigh less.
      const float f = facing[x];
      const float reliable = weight[x] / std::max(1e-3f, f * f);
      const float w = std::min(1.0f, reliable) * std::min(1.0f, 2 * f) * agreement;
      for (int c = 0; c < 3; ++c) out[x][c] = cv::saturate_cast<std::uint8_t>(colour[x][c]);
      out[x][3] = cv::saturate_cast<std::uint8_t>(255 * w);
    }
  }
  return rgba;
}

}  // namespace at
