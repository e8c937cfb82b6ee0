// Where a person seen by one camera is in the world: BlazePose's hips-centred metric landmarks
// placed in the camera's frame (the translation that makes them project onto the image
// landmarks, a robust least-squares problem per frame), the depth made consistent over time (a
// constant-velocity Kalman filter on that translation, trusting the image across the ray and
// the body's size along it), and a floor: the calibration's when the camera is calibrated, else
// a plane fitted to the feet at their contacts with the body's average up as its prior. Output is
// our world: +Y up, metres, the floor at y = 0. Causal: frame t uses what frames 0..t showed (the
// uncalibrated floor settles as contacts come in, typically within the first second).
#pragma once

#include <array>
#include <deque>
#include <optional>

#include <Eigen/Core>

#include "perception/blazepose.h"
#include "common/camera.h"

namespace at {

// A phone's main camera: 26 mm (35 mm equivalent), i.e. about 80 degrees across the diagonal.
constexpr double kDefaultDiagonalFovDegrees = 79.5;
// Intrinsics of a pinhole camera of that diagonal field of view, principal point at the centre.
// Throws std::invalid_argument outside 10..170 degrees or for an empty image.
Eigen::Matrix3d intrinsicsFromDiagonalFov(int width, int height, double degrees);

// One frame's landmarks in the camera's frame (metres, OpenCV axes: x right, y down, z forward).
struct PlacedLandmarks {
  bool found = false;
  Eigen::Vector3d root = Eigen::Vector3d::Zero();           // the hips' midpoint
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> joints;  // root + the turned world landmarks
  double rmsPixels = 0;                                     // reprojection error of the joints used
  int used = 0;                                             // joints that took part
};

// The translation (and the turn of the model's view ray onto the camera's) that makes
// `pose.world` project onto `pose.image` through K: Huber-weighted least squares over the joints
// at least `minVisibility` visible. Nothing found with fewer than 6 such joints.
PlacedLandmarks placeInCamera(const PoseLandmarks& pose, const Eigen::Matrix3d& K, double minVisibility = 0.5);

// Constant-velocity Kalman filter on a 3D position measured by one camera: the measurement's
// noise is small across the viewing ray and large along it (depth comes from the body's size).
class RayDepthFilter {
 public:
  struct Settings {
    double acceleration = 3.0;   // m/s^2, the process noise (a person walking, turning, jumping)
    double acrossRay = 0.01;     // m at 1 m depth, across the ray (the image)
    double alongRay = 0.04;      // m per m of depth, along the ray (the body's scale)
    double forgetSeconds = 1.0;  // a person unseen for longer starts afresh
  };
  RayDepthFilter() : RayDepthFilter(Settings{}) {}
  explicit RayDepthFilter(Settings s) : settings_(s) {}
  Eigen::Vector3d update(const Eigen::Vector3d& measured, double seconds);
  void reset() { initialised_ = false; }
  bool initialised() const { return initialised_; }

 private:
  Settings settings_;
  bool initialised_ = false;
  double time_ = 0;
  Eigen::Matrix<double, 6, 1> x_;
  Eigen::Matrix<double, 6, 6> P_;
};

// The floor in the camera's frame: unit normal `up` (towards the sky) and the camera's height
// above it, so that a point p is at height up.p + height.
struct FloorPlane {
  Eigen::Vector3d up = Eigen::Vector3d(0, -1, 0);
  double height = 1.5;
  // Camera -> world: +Y = up, +X = the camera's right along the floor, the origin on the floor
  // under the camera (which looks towards -Z).
  Camera cameraOver(int width, int height, const Eigen::Matrix3d& K) const;
  double pitchDegrees() const;  // the camera's optical axis below the horizon (> 0: looking down)
};

// Which feet rest, frame by frame: each foot's lowest point (heel or toe) along `up`, resting
// when it moved slower than `speed` over the last `window` seconds (a window, not a frame: at
// 60 fps a centimetre of jitter is already 0.6 m/s) and it is not above the other by more than
// `aboveOther`.
class RestingFeet {
 public:
  struct Settings {
    double speed = 0.35;       // m/s
    double window = 0.12;      // s
    double aboveOther = 0.05;  // m
  };
  RestingFeet() : RestingFeet(Settings{}) {}
  explicit RestingFeet(Settings s) : settings_(s) {}
  struct Foot {
    Eigen::Vector3d sole = Eigen::Vector3d::Zero();
    bool resting = false;
  };
  // `first`: nothing seen before (the lower foot rests: a person is taken to stand at the start).
  std::array<Foot, 2> update(const PlacedLandmarks& p, const Eigen::Vector3d& up, double seconds);
  void reset() { history_.clear(); }

 private:
  Settings settings_;
  struct Seen {
    double seconds;
    std::array<Eigen::Vector3d, 2> soles;
  };
  std::deque<Seen> history_;
};

// Fits the floor to the feet where they rest, causally. The floor is the lowest surface the feet
// rested on: feet resting well above it (a platform, a jump's apex) do not move it; both feet
// staying well below it (stepping down from a platform) make that level the floor.
class FloorEstimator {
 public:
  struct Settings {
    double contactAbove = 0.06;    // m: a resting foot higher than this above the floor is not on it
    double newLevelBelow = 0.10;   // m: both feet this far below the floor ...
    double newLevelSeconds = 0.5;  // ... for this long (and `newLevelSamples` frames) are on a lower floor
    int newLevelSamples = 8;
    double priorSpread = 0.5;      // m: the body's up counts as much as contacts spread this far
    std::size_t maxSamples = 600;  // contact samples kept (the oldest go)
  };
  FloorEstimator() : FloorEstimator(Settings{}) {}
  explicit FloorEstimator(Settings s) : settings_(s) {}
  // One frame's landmarks in the camera's frame; returns the floor as known now.
  const FloorPlane& update(const PlacedLandmarks& p, double seconds);
  const FloorPlane& floor() const { return floor_; }
  bool settled() const { return contacts_ >= 10; }
  void reset();

 private:
  void refit();
  Settings settings_;
  FloorPlane floor_;
  RestingFeet feet_;
  Eigen::Vector3d upSum_ = Eigen::Vector3d::Zero();
  std::deque<Eigen::Vector3d> samples_;
  std::deque<std::pair<double, Eigen::Vector3d>> below_;  // seconds, the lower foot, while below the floor
  bool started_ = false;
  int contacts_ = 0;
};

// Depth from a known floor: BlazePose's metric landmarks have an average person's size and a
// pose-dependent error in it, so the depth they give drifts by several per cent; a resting foot is
// on the floor, and the ray through it meets the floor at one depth. The body is scaled about the
// camera (its picture unchanged) by the median ratio of the last `window` seconds of resting
// feet, held while no foot rests (a jump), within 0.7..1.4.
class FloorScale {
 public:
  explicit FloorScale(double window = 0.25) : window_(window) {}
  double update(const PlacedLandmarks& p, const FloorPlane& floor, double seconds);
  double scale() const { return scale_; }
  void reset();

 private:
  double window_;
  RestingFeet feet_;
  std::deque<std::pair<double, double>> ratios_;  // seconds, ratio
  double scale_ = 1.0;
};

// Landmarks per frame -> world joints (+Y up, floor at y = 0). With a calibrated camera (R, t
// world-to-camera in a Y-up world) the world is the calibration's; else the floor estimator's,
// the origin on the floor under the camera. Once there is a floor, resting feet fix the depth
// (FloorScale). A
// frame without the person ends the depth filter's track (a person found again starts afresh).
class MonocularTrajectory {
 public:
  // `camera`: the intrinsics (and, when `calibrated`, the extrinsics) of the video's camera.
  MonocularTrajectory(const Camera& camera, bool calibrated);
  // Nothing when the person cannot be placed (too few visible joints).
  std::optional<std::array<Eigen::Vector3d, kBlazePoseLandmarks>> process(const PoseLandmarks& pose, double seconds);
  void reset();
  // The camera as placed in the output world now (calibrated: as given).
  Camera camera() const;
  const FloorPlane& floor() const { return floorEstimator_.floor(); }

 private:
  Camera camera_;
  bool calibrated_;
  RayDepthFilter depth_;
  FloorEstimator floorEstimator_;
  FloorScale scale_;
};

}  // namespace at
