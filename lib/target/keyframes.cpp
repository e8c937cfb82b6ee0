#include "target/keyframes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace at {

namespace {

// BlazePose's landmark numbers.
constexpr int kLeftShoulder = 11, kRightShoulder = 12, kLeftElbow = 13, kRightElbow = 14, kLeftHip = 23, kRightHip = 24,
              kLeftKnee = 25, kRightKnee = 26;

double degreesBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double n = a.norm() * b.norm();
  if (!(n > 1e-9)) return 0;
  return std::acos(std::clamp(a.dot(b) / n, -1.0, 1.0)) * 180 / M_PI;
}

double yawDifference(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return d > 180 ? 360 - d : d;
}

}  // namespace

ViewDescriptor describeView(const PoseLandmarks& l, double sharpness) {
  ViewDescriptor d;
  const auto& w = l.world;
  // The body's left-right line (hips and shoulders together): along the camera's x when the person
  // faces the camera (their left on the picture's right), along its depth when seen from the side.
  const Eigen::Vector3d across = (w[kLeftHip] - w[kRightHip]) + (w[kLeftShoulder] - w[kRightShoulder]);
  d.yawDegrees = std::atan2(across.z(), across.x()) * 180 / M_PI;
  const Eigen::Vector3d down = 0.5 * (w[kLeftHip] + w[kRightHip]) - 0.5 * (w[kLeftShoulder] + w[kRightShoulder]);
  d.limbDegrees = {degreesBetween(w[kLeftElbow] - w[kLeftShoulder], down), degreesBetween(w[kRightElbow] - w[kRightShoulder], down),
                   degreesBetween(w[kLeftKnee] - w[kLeftHip], down), degreesBetween(w[kRightKnee] - w[kRightHip], down)};
  d.sharpness = sharpness;
  return d;
}

double viewDistance(const ViewDescriptor& a, const ViewDescriptor& b) {
  double limbs = 0;
  for (int i = 0; i < 4; ++i) limbs = std::max(limbs, std::abs(a.limbDegrees[i] - b.limbDegrees[i]));
  return yawDifference(a.yawDegrees, b.yawDegrees) + 0.25 * limbs;
}

double frameSharpness(const cv::Mat& rgb, const cv::Rect& box) {
  if (rgb.empty() || rgb.type() != CV_8UC3) throw std::invalid_argument("frameSharpness: an 8-bit RGB image is needed");
  const cv::Rect r = box & cv::Rect(0, 0, rgb.cols, rgb.rows);
  if (r.width < 16 || r.height < 16) return 0;
  cv::Mat gray;
  cv::cvtColor(rgb(r), gray, cv::COLOR_RGB2GRAY);
  if (gray.rows > 512) cv::resize(gray, gray, cv::Size(), 512.0 / gray.rows, 512.0 / gray.rows, cv::INTER_AREA);
  gray.convertTo(gray, CV_32F);
  // Crete-Roffet et al.'s blur effect: blur along one direction with a 9-tap box and see how much
  // of the neighbour-to-neighbour variation goes. A sharp edge loses much of it, an edge blurred
  // already little. Each direction on its own (motion blurs along one); the blurrier one counts.
  double blur = 0;
  for (int dir = 0; dir < 2; ++dir) {
    cv::Mat blurred;
    cv::blur(gray, blurred, dir == 0 ? cv::Size(9, 1) : cv::Size(1, 9));
    const int dx = dir == 0 ? 1 : 0, dy = 1 - dx;
    double original = 0, kept = 0;
    for (int y = 8; y + dy < gray.rows - 8; ++y)
      for (int x = 8; x + dx < gray.cols - 8; ++x) {
        const double df = std::abs(gray.at<float>(y + dy, x + dx) - gray.at<float>(y, x));
        const double db = std::abs(blurred.at<float>(y + dy, x + dx) - blurred.at<float>(y, x));
        original += df;
        kept += std::max(0.0, df - db);
      }
    if (!(original > 1.0 * (gray.rows - 16) * (gray.cols - 16) * 0.05)) return 0;  // a flat picture
    blur = std::max(blur, (original - kept) / original);
  }
  return std::clamp(1.0 - blur, 0.0, 1.0);
}

cv::Rect personBox(const PoseLandmarks& l, int width, int height) {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    x0 = std::min(x0, l.image[i].x()), x1 = std::max(x1, l.image[i].x());
    y0 = std::min(y0, l.image[i].y()), y1 = std::max(y1, l.image[i].y());
  }
  if (!(x1 > x0 && y1 > y0)) return {};
  // The landmarks stop at the eyes and the heels: a margin for the head's top, the hair and the soles.
  const double mx = 0.15 * (x1 - x0) + 0.05 * (y1 - y0), my = 0.1 * (y1 - y0);
  const cv::Rect r(cv::Point(static_cast<int>(std::floor(x0 - mx)), static_cast<int>(std::floor(y0 - 1.5 * my))),
                   cv::Point(static_cast<int>(std::ceil(x1 + mx)), static_cast<int>(std::ceil(y1 + my))));
  return r & cv::Rect(0, 0, width, height);
}

bool cutOffByFrameEdge(const PoseLandmarks& l, int width, int height) {
  // BlazePose places every landmark, those the frame does not hold too (with a low presence):
  // one outside the frame, or at its very edge, is a part of the person the frame cuts off.
  const double mx = 0.01 * width, my = 0.01 * height;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    const Eigen::Vector3d& p = l.image[i];
    if (p.x() < mx || p.y() < my || p.x() > width - mx || p.y() > height - my) return true;
  }
  return false;
}

KeyframeSelector::KeyframeSelector(int capacity) : capacity_(capacity) {
  if (capacity < 1) throw std::invalid_argument("KeyframeSelector: the capacity must be at least 1");
}

int KeyframeSelector::yawBin(const ViewDescriptor& d) const {
  const double w = 360.0 / capacity_;
  const int b = static_cast<int>(std::floor((d.yawDegrees + 180.0) / w));
  return ((b % capacity_) + capacity_) % capacity_;
}

int KeyframeSelector::offer(const ViewDescriptor& d) {
  if (static_cast<int>(kept_.size()) < capacity_) {
    kept_.push_back(d);
    return static_cast<int>(kept_.size()) - 1;
  }
  std::vector<std::vector<int>> bins(capacity_);
  for (int i = 0; i < capacity_; ++i) bins[yawBin(kept_[i])].push_back(i);
  const int mine = yawBin(d);
  // A side of the body no kept view shows: the new view takes a slot from the fullest bin.
  std::vector<int> group = bins[mine];
  bool newSide = group.empty();
  if (newSide)
    group = *std::max_element(bins.begin(), bins.end(), [](const auto& a, const auto& b) { return a.size() < b.size(); });
  // Within the group (and the new view, index capacity_, unless it is of a new side) the view that
  // adds least goes: its distance to the nearest other (a degree added, so that of two alike views
  // the sharper stays) times its sharpness; between equals, the one whose second-nearest is nearer
  // (the ends of a run of frames stay, its inside thins out); on a tie the new one.
  if (!newSide) group.push_back(capacity_);
  const auto at = [&](int i) -> const ViewDescriptor& { return i == capacity_ ? d : kept_[i]; };
  int drop = group.back();
  double least = std::numeric_limits<double>::infinity(), leastSecond = least;
  for (auto it = group.rbegin(); it != group.rend(); ++it) {
    const int i = *it;
    double nearest = std::numeric_limits<double>::infinity(), second = nearest;
    for (int j : group) {
      if (j == i) continue;
      const double dist = viewDistance(at(i), at(j));
      if (dist < nearest) second = nearest, nearest = dist;
      else if (dist < second) second = dist;
    }
    if (group.size() == 1) nearest = second = 0;
    const double adds = (nearest + 1) * (0.05 + at(i).sharpness);
    const bool equal = std::abs(adds - least) <= 1e-9 * std::max(1.0, least);
    if ((!equal && adds < least) || (equal && second < leastSecond)) least = adds, leastSecond = second, drop = i;
  }
  if (drop == capacity_) return -1;
  kept_[drop] = d;
  return drop;
}

std::vector<int> viewOrder(const std::vector<ViewDescriptor>& views) {
  std::vector<int> order;
  if (views.empty()) return order;
  std::vector<bool> taken(views.size(), false);
  int first = 0;
  double bestScore = -1;
  for (size_t i = 0; i < views.size(); ++i) {
    const double score = views[i].sharpness * (1 + std::cos(views[i].yawDegrees * M_PI / 180)) / 2;
    if (score > bestScore) bestScore = score, first = static_cast<int>(i);
  }
  order.push_back(first);
  taken[first] = true;
  while (order.size() < views.size()) {
    int next = -1;
    double far = -1;
    for (size_t i = 0; i < views.size(); ++i) {
      if (taken[i]) continue;
      double nearest = std::numeric_limits<double>::infinity();
      for (int j : order) nearest = std::min(nearest, viewDistance(views[i], views[j]));
      const double score = nearest * (0.5 + 0.5 * views[i].sharpness);
      if (score > far) far = score, next = static_cast<int>(i);
    }
    order.push_back(next);
    taken[next] = true;
  }
  return order;
}

std::string frameRanges(const std::vector<int>& frames) {
  std::vector<int> f = frames;
  std::sort(f.begin(), f.end());
  f.erase(std::unique(f.begin(), f.end()), f.end());
  std::string out;
  for (size_t i = 0; i < f.size();) {
    size_t j = i;
    while (j + 1 < f.size() && f[j + 1] == f[j] + 1) ++j;
    if (!out.empty()) out += ", ";
    out += std::to_string(f[i]);
    if (j > i) out += "-" + std::to_string(f[j]);
    i = j + 1;
  }
  return out;
}

}  // namespace at
