#include "render/body_framing.h"

#include <algorithm>
#include <cmath>

namespace at {

Eigen::Vector3d bodyFacing(const BodyPose& pose) {
  const double angle = pose[0].norm();
  Eigen::Vector3d f = Eigen::Vector3d::UnitZ();
  if (angle > 1e-12) f = Eigen::AngleAxisd(angle, pose[0] / angle) * f;
  f.y() = 0;
  return f.norm() > 1e-6 ? f.normalized() : Eigen::Vector3d::UnitZ();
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

}  // namespace at
