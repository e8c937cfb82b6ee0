#include "render/skeleton_sheet.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace at {

namespace {
cv::Scalar sideColour(const std::string& joint, double shade) {
  std::string n = joint;
  for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const bool left = n.rfind("left", 0) == 0 || (n.size() > 1 && n[0] == 'l' && std::isupper(static_cast<unsigned char>(joint[1])));
  const bool right = n.rfind("right", 0) == 0 || (n.size() > 1 && n[0] == 'r' && std::isupper(static_cast<unsigned char>(joint[1])));
  // BGR: left blue, right red, the trunk grey; later frames darker.
  if (left) return cv::Scalar(220 * shade + 30, 90 * shade, 20);
  if (right) return cv::Scalar(20, 60 * shade, 220 * shade + 30);
  return cv::Scalar(110 * shade, 110 * shade, 110 * shade);
}
}  // namespace

cv::Mat drawSkeletonSheet(const std::vector<SkeletonSequence>& sequences, const std::vector<std::string>& labels,
                          const SheetOptions& o) {
  const int rows = static_cast<int>(sequences.size());
  if (rows == 0) return cv::Mat(o.stripHeight, o.width, CV_8UC3, cv::Scalar(250, 250, 250));

  // The main horizontal direction of travel (of the first sequence's pelvis), and a common scale.
  Eigen::Vector2d axis(0, 1);
  {
    const auto& f = sequences[0].frames;
    const int root = f.front().layout->root();
    const Eigen::Vector3d d = f.back().position[root] - f.front().position[root];
    if (std::hypot(d.x(), d.z()) > 0.2) axis = Eigen::Vector2d(d.x(), d.z()).normalized();
  }
  double uMin = 1e9, uMax = -1e9, yMax = 0.5;
  for (const auto& seq : sequences)
    for (const auto& s : seq.frames)
      for (int j = 0; j < s.size(); ++j) {
        if (!s.valid(j)) continue;
        const double u = axis.dot(Eigen::Vector2d(s.position[j].x(), s.position[j].z()));
        uMin = std::min(uMin, u);
        uMax = std::max(uMax, u);
        yMax = std::max(yMax, s.position[j].y());
      }
  const double margin = 30;
  const double scale = std::min((o.width - 2 * margin) / std::max(0.5, uMax - uMin), (o.stripHeight - 2 * margin) / (yMax + 0.05));
  // As wide as the motion needs at that scale (a label's width at least), at most options.width.
  const int width = std::clamp(static_cast<int>(2 * margin + (uMax - uMin) * scale), 480, o.width);
  cv::Mat sheet(rows * o.stripHeight, width, CV_8UC3, cv::Scalar(250, 250, 250));

  for (int r = 0; r < rows; ++r) {
    const SkeletonSequence& seq = sequences[r];
    const int top = r * o.stripHeight;
    const double floorY = top + o.stripHeight - margin;
    auto project = [&](const Eigen::Vector3d& p) {
      const double u = axis.dot(Eigen::Vector2d(p.x(), p.z()));
      return cv::Point(static_cast<int>(std::lround(margin + (u - uMin) * scale)), static_cast<int>(std::lround(floorY - p.y() * scale)));
    };
    cv::line(sheet, cv::Point(0, static_cast<int>(floorY)), cv::Point(width, static_cast<int>(floorY)), cv::Scalar(180, 180, 180), 1);
    if (r > 0) cv::line(sheet, cv::Point(0, top), cv::Point(width, top), cv::Scalar(0, 0, 0), 1);
    if (seq.frames.empty()) continue;
    const JointLayout& l = *seq.frames[0].layout;
    const int la = l.indexOf(Landmark::LAnkle), ra = l.indexOf(Landmark::RAnkle);
    // Every frame's ankles: where feet stay, dots pile up.
    for (const auto& s : seq.frames) {
      if (la >= 0 && s.valid(la)) cv::circle(sheet, project(s.position[la]), 1, cv::Scalar(200, 120, 40), cv::FILLED);
      if (ra >= 0 && s.valid(ra)) cv::circle(sheet, project(s.position[ra]), 1, cv::Scalar(40, 80, 200), cv::FILLED);
    }
    const int n = static_cast<int>(seq.frames.size());
    const int figures = std::max(1, std::min(o.figures, n));
    for (int k = 0; k < figures; ++k) {
      const int f = figures == 1 ? 0 : static_cast<int>(std::lround(static_cast<double>(k) * (n - 1) / (figures - 1)));
      const Skeleton& s = seq.frames[f];
      const double shade = 1.0 - 0.6 * k / std::max(1, figures - 1);
      for (int j = 0; j < s.size(); ++j) {
        const int p = l.parents[j];
        if (p < 0 || !s.valid(j) || !s.valid(p)) continue;
        cv::line(sheet, project(s.position[p]), project(s.position[j]), sideColour(l.joints[j], shade), 2, cv::LINE_AA);
      }
    }
    const std::string label = (r < static_cast<int>(labels.size()) ? labels[r] : std::string()) + "  (" +
                              std::to_string(n) + " frames, " + l.name + ")";
    cv::putText(sheet, label, cv::Point(10, top + 22), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  return sheet;
}

}  // namespace at
