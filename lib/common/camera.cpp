#include "common/camera.h"

#include <algorithm>
#include <limits>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

namespace at {

Camera movedWithWorld(const Camera& c, double scale, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  // x' = s Q x + d, so x = Q^T (x' - d) / s and R x + t = (R Q^T x' - R Q^T d + s t) / s: the
  // same ray (a camera's pixels do not change when its coordinates are scaled).
  Camera out = c;
  out.R = c.R * rotation.transpose();
  out.t = scale * c.t - out.R * translation;
  return out;
}

Camera resizedCamera(const Camera& c, int width, int height) {
  Camera out = c;
  out.width = width;
  out.height = height;
  const double sx = static_cast<double>(width) / c.width, sy = static_cast<double>(height) / c.height;
  out.K(0, 0) *= sx;
  out.K(0, 1) *= sx;
  out.K(1, 1) *= sy;
  out.K(0, 2) = (c.K(0, 2) + 0.5) * sx - 0.5;
  out.K(1, 2) = (c.K(1, 2) + 0.5) * sy - 0.5;
  return out;
}

Eigen::Vector2d Camera::project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d p = K * toCamera(world);
  return p.head<2>() / p.z();
}

FloorView::FloorView(const Camera& camera, double stature, const Eigen::Vector2d& start, double floorY, double width,
                     double margin, double minScale, double maxScale)
    : camera_(camera), stature_(stature), floorY_(floorY), width_(width), margin_(margin), minScale_(minScale),
      maxScale_(maxScale), startHeight_(0) {
  startHeight_ = pixelHeight(start);
}

double FloorView::pixelHeight(const Eigen::Vector2d& p) const {
  const Eigen::Vector3d foot(p.x(), floorY_, p.y()), head(p.x(), floorY_ + stature_, p.y());
  if (camera_.toCamera(foot).z() < 0.1 || camera_.toCamera(head).z() < 0.1) return 0;
  return (camera_.project(foot) - camera_.project(head)).norm();
}

double FloorView::slack(const Eigen::Vector2d& p) const {
  return slack(p, Eigen::AlignedBox3d(Eigen::Vector3d(-0.5 * width_, 0, -0.5 * width_),
                                      Eigen::Vector3d(0.5 * width_, stature_, 0.5 * width_)));
}

double FloorView::slack(const Eigen::Vector2d& p, const Eigen::AlignedBox3d& body) const {
  const double frame = camera_.height;
  double room = std::numeric_limits<double>::infinity();
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d c(p.x() + ((corner & 1) ? body.max().x() : body.min().x()),
                            floorY_ + ((corner & 2) ? body.max().y() : body.min().y()),
                            p.y() + ((corner & 4) ? body.max().z() : body.min().z()));
    const double depth = camera_.toCamera(c).z();
    if (depth < 0.1) return -1.0 + depth;  // behind the camera: out, and worse the further
    const Eigen::Vector2d u = camera_.project(c);
    room = std::min({room, u.x(), camera_.width - 1 - u.x(), u.y(), camera_.height - 1 - u.y()});
  }
  double slack = room / frame - margin_;
  if (startHeight_ > 0) {  // neither much larger nor much smaller than at the start
    const double scale = pixelHeight(p) / startHeight_;
    slack = std::min({slack, 0.25 * (maxScale_ - scale), 0.25 * (scale - minScale_)});
  }
  return slack;
}

namespace {
std::vector<double> parseNumbers(const std::string& text, size_t count, const char* what) {
  std::vector<double> v;
  std::string s = text;
  for (char& ch : s)
    if (ch == ',') ch = ' ';
  std::istringstream in(s);
  double x;
  while (in >> x) {
    if (!std::isfinite(x)) throw std::invalid_argument(std::string(what) + ": not a finite number in '" + text + "'");
    v.push_back(x);
  }
  if (!in.eof() || v.size() != count)
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(count) + " numbers, got '" + text + "'");
  return v;
}
}  // namespace

Eigen::Matrix3d parseIntrinsics(const std::string& text) {
  const auto v = parseNumbers(text, 4, "intrinsics fx,fy,cx,cy");
  if (v[0] <= 0 || v[1] <= 0) throw std::invalid_argument("intrinsics: focal lengths must be positive in '" + text + "'");
  Eigen::Matrix3d K;
  K << v[0], 0, v[2], 0, v[1], v[3], 0, 0, 1;
  return K;
}

void parseExtrinsics(const std::string& text, Eigen::Matrix3d& R, Eigen::Vector3d& t) {
  const auto v = parseNumbers(text, 6, "extrinsics rx,ry,rz,tx,ty,tz");
  const Eigen::Vector3d r(v[0], v[1], v[2]);
  R = r.norm() < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
  t = Eigen::Vector3d(v[3], v[4], v[5]);
}

}  // namespace at

namespace at {

Camera FollowingCamera::follow(const Eigen::Vector3d& pelvis, double dt) {
  const double a = dt <= 0 || seconds_ <= 0 ? 1.0 : 1.0 - std::exp(-dt / seconds_);
  smoothed_ += a * (pelvis - smoothed_);
  Eigen::Vector3d shift = smoothed_ - anchor_;
  shift.y() = 0;  // over the floor only: the body may crouch or jump in the frame
  Camera c = start_;
  c.t = start_.t - start_.R * shift;
  return c;
}

}  // namespace at
