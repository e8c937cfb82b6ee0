#include "render/camera.h"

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

Eigen::Vector3d bodyFacing(const BodyPose& pose) {
  const double angle = pose[0].norm();
  Eigen::Vector3d f = Eigen::Vector3d::UnitZ();
  if (angle > 1e-12) f = Eigen::AngleAxisd(angle, pose[0] / angle) * f;
  f.y() = 0;
  return f.norm() > 1e-6 ? f.normalized() : Eigen::Vector3d::UnitZ();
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

Camera cameraFramingBody(int width, int height, const Vertices& skin, const Eigen::Vector3d& facing,
                         double verticalFovDegrees, double elevationDegrees) {
  Camera c;
  c.width = width;
  c.height = height;
  const double tanHalf = std::tan(verticalFovDegrees * M_PI / 360.0);
  const double f = 0.5 * height / tanHalf;
  c.K << f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1;

  const Eigen::Vector3d front = Eigen::Vector3d(facing.x(), 0, facing.z()).normalized();
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d right = up.cross(front);  // the camera's right, looking back at the body
  const Eigen::Vector3f lo = skin.colwise().minCoeff(), hi = skin.colwise().maxCoeff();
  const Eigen::Vector3d centre = (0.5 * (lo + hi)).cast<double>();
  double halfWidth = 0, halfDepth = 0;
  for (Eigen::Index i = 0; i < skin.rows(); ++i) {
    const Eigen::Vector3d d = skin.row(i).transpose().cast<double>() - centre;
    halfWidth = std::max(halfWidth, std::abs(d.dot(right)));
    halfDepth = std::max(halfDepth, std::abs(d.dot(front)));
  }
  const double halfHeight = 0.5 * (hi.y() - lo.y());
  const double margin = 1.2;
  const double tanHalfH = tanHalf * width / height;
  const double distance = margin * std::max(halfHeight / tanHalf, halfWidth / tanHalfH) + halfDepth;
  const double e = elevationDegrees * M_PI / 180.0;
  const Eigen::Vector3d toEye = std::cos(e) * front + std::sin(e) * up;
  const Eigen::Vector3d eye = centre + distance * toEye;
  // Rows: camera x (right in the image), y (down), z (forward, towards the body).
  const Eigen::Vector3d z = -toEye, x = z.cross(up).normalized(), y = z.cross(x);
  c.R.row(0) = x.transpose();
  c.R.row(1) = y.transpose();
  c.R.row(2) = z.transpose();
  c.t = -c.R * eye;
  return c;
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
