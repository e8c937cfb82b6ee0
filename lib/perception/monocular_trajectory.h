// Where a person seen by one camera is in the world: BlazePose's hips-centred metric landmarks
// placed in the camera's frame (the translation that makes them project onto the image
// landmarks, a robust least-squares problem per frame), the depth made consistent over time (a
// constant-velocity Kalman filter on that translation, trusting the image across the ray and
// the body's size along it, rejecting depths no body reaches), a floor (the calibration's when the
// camera is calibrated, else a plane fitted to the feet at their contacts with the body's average
// up as its prior), feet planted from the image and held where the ray through them meets the
// floor, and the person's own size from those rays. Output is our world: +Y up, metres, the floor
// at y = 0. Causal: frame t uses what frames 0..t showed (the uncalibrated floor settles as
// contacts come in, typically within the first second).
#pragma once

#include <array>
#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "perception/blazepose.h"
#include "common/camera.h"
#include "skeleton/foot_contact.h"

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
// A depth no moving body can reach from the prediction (beyond `gate` standard deviations of the
// innovation along the ray) is rejected rather than filtered in, the image's part across the ray
// still taken; rejected for longer than `rejectSeconds` in a row, the track starts afresh at the
// measurements (it was the track that was wrong).
// Pinned positions (where a planted foot says the body is) carry the depth while a foot is down.
class RayDepthFilter {
 public:
  struct Settings {
    double acceleration = 1.0;   // m/s^2, the process noise (a person walking, turning, jumping)
    double acrossRay = 0.01;     // m at 1 m depth, across the ray (the image)
    double alongRay = 0.04;      // m per m of depth, along the ray (the body's scale)
    // m, a position a planted foot gives, along the ray and across it: the foot's own place is
    // sure, but the body's landmarks from the hips to the foot are not (on Pose2Sim, trusting them
    // more than the body's size shook the pelvis and moved it away from the lab's).
    double pinnedAlong = 0.15;
    double pinnedAcross = 0.2;
    double pinnedSeconds = 0.4;  // a foot that landed is trusted fully after this (10x the noise at landing)
    double gate = 4.0;           // standard deviations (Mahalanobis) of the innovation
    double rejectSeconds = 0.3;  // rejected this long in a row: start afresh
    double forgetSeconds = 1.0;  // a person unseen for longer starts afresh
  };
  RayDepthFilter() : RayDepthFilter(Settings{}) {}
  explicit RayDepthFilter(Settings s) : settings_(s) {}
  struct Pinned {
    Eigen::Vector3d position;  // where the body is, by a planted foot
    double since = 0;          // seconds since that foot landed
  };
  Eigen::Vector3d update(const Eigen::Vector3d& measured, double seconds, const std::vector<Pinned>& pinned = {});
  // Where the filter expects the position at `seconds` (the last estimate when not initialised).
  Eigen::Vector3d predict(double seconds) const;
  void reset() { initialised_ = false; }
  bool initialised() const { return initialised_; }
  int rejected() const { return rejectedTotal_; }  // measurements rejected since construction

 private:
  void correct(const Eigen::Vector3d& z, const Eigen::Matrix3d& R);
  Settings settings_;
  bool initialised_ = false;
  double time_ = 0, rejectedSince_ = -1;
  int rejectedTotal_ = 0;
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
  // Where the ray from the camera along `direction` meets the floor raised by `level`; nothing
  // when it points at or above the horizon.
  std::optional<Eigen::Vector3d> meetRay(const Eigen::Vector3d& direction, double level = 0) const;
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
  int levels() const { return levels_; }  // new levels taken (a step down) since the reset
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
  int contacts_ = 0, levels_ = 0;
};

// Which feet are planted, from the image and the world together: a foot is planted while its
// heel and toe are both seen and both slow in the image (pixels per second turned into metres
// across the ray at the foot's depth, which the body-size depth does not disturb), and the foot
// is low: near the floor, or not above the other foot. Hysteresis (slower and lower to plant than
// to lift) keeps the contacts from flickering; so does a planted foot unseen for a moment staying
// planted. A planted foot lifts when it is surely fast (its speed past the threshold by more than
// the landmarks' scatter explains) or rises; while the other foot is well up in the air it carries
// the body, and only rising lifts it (so a foot pivoting or sliding under a body on one leg is
// held). A planted foot's rising is judged on its recent heights' median, not one frame's. A foot
// is never planted while unseen otherwise.
class PlantedFeet {
 public:
  struct Settings {
    double plantSpeed = 0.3;    // m/s: the foot slower than this over `window` is planted ...
    double liftSpeed = 0.6;     // ... until surely faster than this: by `liftSure` standard errors of that speed
    // (a still foot's landmarks scatter, and at 30 fps, where a window holds 7 of them, a line
    // through them can look fast; a foot that lifts moves along a line)
    double liftSure = 2.0;
    double window = 0.2;        // s: the speed is a robust line through the window (at 60 fps a pixel of jitter is fast)
    double aboveOther = 0.05;   // m: a foot this much higher than the other is not planted ...
    double nearFloor = 0.08;    // ... unless this near the floor
    double lifted = 0.15;       // m above the floor and the other foot: lifted, whatever its speed ...
    // m: a foot carrying the body (the other `lifted` above it) carries it until the other comes
    // down to this above it (hysteresis: near `lifted` the heights' noise would flip it frame by
    // frame, and each flip hands the lift to the image speed, which a wandering landmark fakes)
    double stillBearing = 0.08;
    double standing = 0.4;      // ... unless it stays slow this long (s) above the floor: it stands on something
    double minVisibility = 0.5;
    double hiddenHold = 0.15;   // s: a planted foot unseen this long at most stays planted (a leg passing in front)
  };
  // Whether a planted foot has risen (above the floor, above the other foot, or the other foot
  // above it) is judged on each foot's median height over its last three frames: the model now and
  // then puts a foot centimetres off for one frame (both feet at one height, where it loses which
  // is which), and a held foot let go there slides to wherever its landmarks go before it is
  // planted again. A foot that lifts rises frame after frame, and is seen to a frame later.
  static constexpr int kRecentHeights = 3;
  PlantedFeet() : PlantedFeet(Settings{}) {}
  explicit PlantedFeet(Settings s) : settings_(s) {}
  struct Foot {
    bool seen = false, planted = false;
    int sole = -1;        // the landmark nearer the floor (heel or toe)
    Eigen::Vector3d position = Eigen::Vector3d::Zero();  // that landmark, in the camera's frame
  };
  // `placed`: the landmarks in the camera's frame (metres); `floor` in the same frame, raised by
  // `level`; `focal`: the camera's focal length in pixels.
  // `floor`: nullptr while it is not known (then only the feet's heights against each other count).
  const std::array<Foot, 2>& update(const PoseLandmarks& pose, const PlacedLandmarks& placed, const FloorPlane* floor,
                                    double level, double focal, double seconds);
  const std::array<Foot, 2>& feet() const { return feet_; }
  const Settings& settings() const { return settings_; }
  void reset();

 private:
  Settings settings_;
  struct Seen {
    double seconds;
    std::array<Eigen::Vector2d, 2> image;  // left, right
    std::array<bool, 2> seen;
    std::array<double, 2> height;          // the soles' heights (as `update` measures them)
  };
  // A foot's height over its last `kRecentHeights` seen frames in the window, the median.
  double recentHeight(int side) const;
  std::deque<Seen> history_;
  std::array<Foot, 2> feet_;
  std::array<double, 2> slowSince_ = {-1, -1};  // seconds: slow since then
  std::array<double, 2> unseenSince_ = {-1, -1};  // seconds: unseen since then
  std::array<bool, 2> bearing_ = {false, false};    // carrying the body (the other foot in the air)
};

// The person's size, from the ground: BlazePose's metric landmarks have an average person's size,
// and the ray through a planted foot meets the floor at the depth of the person's own size. The
// ratio of the two over the last `window` seconds of planted feet (median) scales the body about
// the camera (its picture unchanged). It is the person's stature, which does not change: a long
// window, and the scale moves at most `rate` per second once set. Until a foot is planted, what
// start() gave, else 1; within 0.6..1.6.
class BodyScale {
 public:
  struct Settings {
    double window = 10.0;    // s
    double rate = 0.2;       // relative change per second
    int minSamples = 5;
  };
  BodyScale() : BodyScale(Settings{}) {}
  explicit BodyScale(Settings s) : settings_(s) {}
  // `foot`: a planted sole as placed at scale 1, its image ray meeting the floor at `onFloor`.
  void addContact(const Eigen::Vector3d& foot, const Eigen::Vector3d& onFloor, double seconds);
  double update(double seconds);  // the scale now
  double scale() const { return scale_; }
  bool set() const { return set_; }
  // Before any contact: the scale a sole resting on the floor would give (a person taken to stand
  // at the start); the contacts then move it at `rate`, so the body does not jump in depth when
  // they come. Ignored once the scale is set.
  void start(const Eigen::Vector3d& foot, const Eigen::Vector3d& onFloor);
  void reset();

 private:
  Settings settings_;
  std::deque<std::pair<double, double>> ratios_;  // seconds, ratio
  double scale_ = 1.0, time_ = 0;
  bool set_ = false;
};

// The height of the floor under the feet above the known floor (a calibrated one): a person on a
// platform or a step stands above it. Planted soles staying `step` or more away from the level
// for `seconds` (and `samples` contacts) move it there: a step, not a drift, so one foot's noise
// never pulls the feet into the floor or the pelvis down.
class FloorLevel {
 public:
  struct Settings {
    double step = 0.12;      // m: a stair's riser is 15-18 cm
    double seconds = 0.5;
    int samples = 8;
  };
  FloorLevel() : FloorLevel(Settings{}) {}
  explicit FloorLevel(Settings s) : settings_(s) {}
  // A planted sole's height above the known floor.
  double update(double height, double seconds);
  double level() const { return level_; }
  void reset();

 private:
  Settings settings_;
  double level_ = 0;
  std::deque<std::pair<double, double>> away_;  // seconds, height, while away from the level
};

// Landmarks per frame -> world joints (+Y up, floor at y = 0). With a calibrated camera (R, t
// world-to-camera in a Y-up world) the world is the calibration's; else the floor estimator's,
// the origin on the floor under the camera. Once there is a floor, a foot that lands is anchored
// where the ray through it meets the floor under the feet (FloorLevel), and while it stays planted
// that anchor tells the depth filter where the body is; the body's size comes from the same rays
// (BodyScale, calibrated only: without a calibration the floor itself is in the body's units).
// Planted feet are held where they landed (FootLock: two-bone IK; where the leg cannot reach, the
// shin stretches).
// Causal, no lag. A frame without the person ends the depth filter's track (a person found again
// starts afresh).
class MonocularTrajectory {
 public:
  // `camera`: the intrinsics (and, when `calibrated`, the extrinsics) of the video's camera.
  MonocularTrajectory(const Camera& camera, bool calibrated);
  // Nothing when the person cannot be placed (too few visible joints). place(), then the planted
  // feet held where they landed.
  std::optional<std::array<Eigen::Vector3d, kBlazePoseLandmarks>> process(const PoseLandmarks& pose, double seconds);
  // process() without holding the feet, for a caller that moves the body first and holds them
  // itself (FixedLagTrajectory): the world joints, with the contacts and the camera of the frame.
  struct Placement {
    std::array<Eigen::Vector3d, kBlazePoseLandmarks> joints;
    FootContacts contacts;
    Camera camera;
  };
  std::optional<Placement> place(const PoseLandmarks& pose, double seconds);
  void reset();
  // The camera as placed in the output world now (calibrated: as given).
  Camera camera() const;
  const FloorPlane& floor() const { return floorEstimator_.floor(); }
  double scale() const { return scale_.scale(); }
  double floorLevel() const { return level_.level(); }
  const std::array<PlantedFeet::Foot, 2>& feet() const { return feet_.feet(); }
  // Seconds the person has been placed in view without a foot ever planted: the depth is then a
  // guess from the body's size (BlazePose's average person), which a caller should say.
  double secondsWithoutContact() const { return everPlanted_ ? 0.0 : placedSeconds_; }
  // How late the contacts are: their speed is a line through the last `window` seconds, so a foot
  // that stops (or starts) is seen to about half a window after it did.
  double contactDelay() const { return feet_.settings().window / 2; }

 private:
  Camera camera_;
  Eigen::Matrix3d Kinv_;  // pixels -> rays
  bool calibrated_;
  RayDepthFilter depth_;
  FloorEstimator floorEstimator_;
  PlantedFeet feet_;
  BodyScale scale_;
  FloorLevel level_;
  FootLock lock_;
  FloorPlane shownFloor_;  // uncalibrated: the floor the output world stands on, eased towards the fitted one
  double shownAt_ = -1;
  int shownLevels_ = 0;
  std::array<Eigen::Vector3d, 2> anchors_;  // where each planted sole landed, in the camera's frame
  std::array<int, 2> anchoredSole_ = {-1, -1};  // which landmark (heel or toe) is anchored
  std::array<double, 2> landedAt_ = {0, 0};
  double anchoredLevel_ = 0;
  bool everPlanted_ = false;
  double placedSeconds_ = 0, lastPlaced_ = -1;
};

// MonocularTrajectory with a fixed lag: each frame comes out `lag` seconds of video later, moved
// to where the frames around it, before and after, say the body was. Over the frames within `lag`
// on both sides (as many after as before, so a steady walk is not drawn back, and a run's first
// and last frames stay where they were), Gaussian-weighted: the body's path (the pelvis) with
// sigma lag/2, as a body's mass moves smoothly; the pose about the pelvis with sigma 22 ms (at
// most lag/2), which halves the power at 6 Hz, the low-pass biomechanics uses for human movement,
// so that a dancer's hands keep their speed. Then the planted feet are held, each contact taken
// from the frame the contacts' delay later (up to the lag): a foot is planted from when it stopped
// and lifts when it started to move, not half a speed window after. A causal filter must
// choose between a late body and a shaking one; with the frames after it the depth's noise, the
// pops where a foot lands or lifts, and the landmarks' jitter average out.
// lag = 0: process() as MonocularTrajectory's, at once.
// Frames without the person (or unplaceable) end a run of frames smoothed together.
class FixedLagTrajectory {
 public:
  FixedLagTrajectory(const Camera& camera, bool calibrated, double lag);
  struct Frame {
    double seconds = 0;
    std::optional<std::array<Eigen::Vector3d, kBlazePoseLandmarks>> joints;  // nothing: a gap
    Camera camera;  // the camera as placed in the output world at that frame
    FootContacts contacts;  // the feet planted (held) in that frame
  };
  // Every frame in order, with the person or not (pose.found false): the frames that are ready
  // now, oldest first; one out for each in, `lag` later.
  std::vector<Frame> process(const PoseLandmarks& pose, double seconds);
  // The frames held (the end of the stream, or of this person), smoothed with what there is.
  std::vector<Frame> flush();
  // Drops what is held and starts afresh (a seek, another person).
  void reset();
  double lag() const { return lag_; }
  const MonocularTrajectory& trajectory() const { return trajectory_; }

 private:
  struct Held {
    double seconds;
    std::optional<MonocularTrajectory::Placement> placed;
    int run;
    bool out = false;  // given already: kept as the past of the frames after it
  };
  Frame emit(std::size_t index);
  void prune();
  MonocularTrajectory trajectory_;
  double lag_;
  FootLock lock_;  // applied as the frames are given, in their order
  double lockedAt_ = -1;  // s: the frame given last to the lock
  std::deque<Held> held_;
  int run_ = 0, lockRun_ = -1;  // the run being given, and the one the lock holds feet for
};

}  // namespace at
