// The one camera type (DESIGN.md "Conventions"): OpenCV pinhole, x right, y down, z forward,
// intrinsics K in pixels, extrinsics R, t world-to-camera, for an image of width x height.
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>


namespace at {

struct Camera {
  int width = 640, height = 480;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d toCamera(const Eigen::Vector3d& world) const { return R * world + t; }
  // Pixel coordinates (OpenCV: the centre of the top-left pixel is (0, 0)).
  Eigen::Vector2d project(const Eigen::Vector3d& world) const;
  Eigen::Vector3d centre() const { return -R.transpose() * t; }
};


// How much room a body standing at a floor point (x, z; the floor at y = `floorY`) has in a
// camera's picture: its box (the stature tall, `width` wide and deep) must lie inside the frame,
// `margin` (a fraction of the frame's height) from the edges, and look between `minScale` and
// `maxScale` times as tall as at `start`. slack() is the least of those margins, as fractions of
// the frame's height: > 0 where the whole body is in view.
class FloorView {
 public:
  FloorView(const Camera& camera, double stature, const Eigen::Vector2d& start, double floorY = 0.0, double width = 0.7,
            double margin = 0.02, double minScale = 0.35, double maxScale = 1.3);
  double slack(const Eigen::Vector2d& p) const;
  // The same for a body in any pose: its box around the feet midpoint at p (x, z relative to p,
  // y above the floor) instead of the standing box.
  double slack(const Eigen::Vector2d& p, const Eigen::AlignedBox3d& body) const;
  double pixelHeight(const Eigen::Vector2d& p) const;  // the body's height in pixels there (0 behind the camera)

 private:
  Camera camera_;
  double stature_, floorY_, width_, margin_, minScale_, maxScale_, startHeight_;
};

// The same camera for an image of another size: focal lengths and principal point scaled per axis
// (pixel centres kept: (c + 0.5) * s - 0.5).
Camera resizedCamera(const Camera& c, int width, int height);
// The camera that sees a world moved by x -> scale * rotation * x + translation (rotation
// orthonormal, scale > 0) as `c` saw it before: the same pixels for the moved points.
Camera movedWithWorld(const Camera& c, double scale, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);

// "fx,fy,cx,cy" -> K. Throws std::invalid_argument on a malformed or non-positive focal length.
Eigen::Matrix3d parseIntrinsics(const std::string& text);
// "rx,ry,rz,tx,ty,tz" (Rodrigues rotation vector, translation in metres) -> R, t.
void parseExtrinsics(const std::string& text, Eigen::Matrix3d& R, Eigen::Vector3d& t);

}  // namespace at

namespace at {

// A camera that keeps its view and distance but slides over the floor with the body (its pelvis,
// smoothed with time constant `seconds`), so a walk stays in the middle of the frame.
class FollowingCamera {
 public:
  FollowingCamera(const Camera& start, const Eigen::Vector3d& pelvis, double seconds = 0.15)
      : start_(start), anchor_(pelvis), smoothed_(pelvis), seconds_(seconds) {}
  // The camera for a frame `dt` seconds after the previous one (dt <= 0: jump to the pelvis).
  Camera follow(const Eigen::Vector3d& pelvis, double dt);

 private:
  Camera start_;
  Eigen::Vector3d anchor_, smoothed_;
  double seconds_;
};

}  // namespace at
