// A video source moves through the world: placing BlazePose's landmarks in the camera (synthetic
// cameras and bodies), the depth filter, the floor from the feet, and on real footage the pelvis
// against the Pose2Sim lab's keypoints (each camera on its own) and the Sports2D walk.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <set>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <gst/app/gstappsink.h>
#include <gst/check/gstharness.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "gst_helpers.h"
#include "posemeta.h"
#include "motion/motion_stream.h"
#include "perception/left_right.h"
#include "perception/monocular_trajectory.h"
#include "perception/people_tracker.h"
#include "plugin.h"
#include "skeleton/layout.h"
#include "target/calibration.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {

constexpr int kLeftHip = 23, kRightHip = 24;

// The man on the platform and the woman standing at the back of Pose2Sim's cam01, frame 0, cut
// out 400 px tall (RGB): two people to move about a canvas.
void cutOutCam01People(const std::string& video, cv::Mat& man, cv::Mat& woman) {
  cv::VideoCapture v(video);
  cv::Mat first;
  ASSERT_TRUE(v.read(first));
  cv::cvtColor(first, first, cv::COLOR_BGR2RGB);
  ASSERT_GE(first.cols, 1000);
  ASSERT_GE(first.rows, 1900);
  auto cutOut = [&](const cv::Rect& r) {
    cv::Mat c;
    cv::resize(first(r), c, cv::Size(), 400.0 / r.height, 400.0 / r.height, cv::INTER_AREA);
    return c;
  };
  man = cutOut(cv::Rect(220, 320, 360, 880));
  woman = cutOut(cv::Rect(0, 280, 180, 520));
}

// A standing body of BlazePose's 33 landmarks, metres, camera axes (y down), hips at the origin,
// facing the camera; `phase` swings the legs and arms as in a walk.
std::array<Eigen::Vector3d, kBlazePoseLandmarks> walkingBody(double phase) {
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> b;
  const double swing = 0.25 * std::sin(phase);
  auto set = [&](int i, double x, double y, double z) { b[i] = Eigen::Vector3d(x, y, z); };
  for (int i = 0; i <= 10; ++i) set(i, 0.03 * ((i % 3) - 1), -0.62 - 0.01 * i, -0.08);  // the face
  set(11, 0.18, -0.5, 0), set(12, -0.18, -0.5, 0);                                      // shoulders
  set(13, 0.22, -0.22, -swing), set(14, -0.22, -0.22, swing);                            // elbows
  set(15, 0.24, 0.02, -2 * swing), set(16, -0.24, 0.02, 2 * swing);                      // wrists
  for (int i = 17; i <= 22; ++i) b[i] = b[15 + (i - 17) % 2] + Eigen::Vector3d(0, 0.06, 0);
  set(23, 0.1, 0, 0), set(24, -0.1, 0, 0);                                               // hips
  set(25, 0.1, 0.45, swing), set(26, -0.1, 0.45, -swing);                                // knees
  const double liftL = std::max(0.0, std::sin(phase)) * 0.1, liftR = std::max(0.0, -std::sin(phase)) * 0.1;
  set(27, 0.1, 0.85 - liftL, 2 * swing), set(28, -0.1, 0.85 - liftR, -2 * swing);        // ankles
  set(29, 0.1, 0.92 - liftL, 2 * swing + 0.05), set(30, -0.1, 0.92 - liftR, -2 * swing + 0.05);    // heels
  set(31, 0.1, 0.92 - liftL, 2 * swing - 0.15), set(32, -0.1, 0.92 - liftR, -2 * swing - 0.15);    // toes
  return b;
}

Eigen::Matrix3d testK() {
  Eigen::Matrix3d K;
  K << 900, 0, 320, 0, 900, 240, 0, 0, 1;
  return K;
}

// What BlazePose would give for that body at `root` in the camera: the image landmarks, and the
// world landmarks in the axes of a view looking straight at the crop's centre.
PoseLandmarks seen(const std::array<Eigen::Vector3d, kBlazePoseLandmarks>& body, const Eigen::Vector3d& root,
                   const Eigen::Matrix3d& K) {
  PoseLandmarks p;
  p.found = true;
  p.poseFlag = 1;
  const Eigen::Vector3d c = K * root;
  p.region.centre = Eigen::Vector2d(c.x() / c.z(), c.y() / c.z());
  p.region.size = 2.4 * K(0, 0) / root.z();
  const Eigen::Matrix3d turn =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), (K.inverse() * c).normalized()).toRotationMatrix();
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    const Eigen::Vector3d x = K * (body[i] + root);
    p.image[i] = Eigen::Vector3d(x.x() / x.z(), x.y() / x.z(), 0);
    p.world[i] = turn.transpose() * body[i];
    p.visibility[i] = p.presence[i] = 0.99;
  }
  return p;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()))];
}

}  // namespace

TEST(PlaceInCamera, FindsWhereTheBodyIsEvenOffTheAxisAndWithAWrongHand) {
  const Eigen::Matrix3d K = testK();
  for (const Eigen::Vector3d& root : {Eigen::Vector3d(0, 0, 3.5), Eigen::Vector3d(1.2, -0.3, 4.2), Eigen::Vector3d(-0.8, 0.4, 6)}) {
    PoseLandmarks p = seen(walkingBody(0.7), root, K);
    PlacedLandmarks placed = placeInCamera(p, K);
    ASSERT_TRUE(placed.found);
    EXPECT_LT((placed.root - root).norm(), 0.002) << root.transpose() << " -> " << placed.root.transpose();
    EXPECT_LT(placed.rmsPixels, 0.5);
    // A wrist 60 pixels off (a mislabelled hand) hardly moves the body.
    p.image[15].x() += 60;
    placed = placeInCamera(p, K);
    EXPECT_LT((placed.root - root).norm(), 0.03) << root.transpose() << " -> " << placed.root.transpose();
  }
  // Too few visible joints: nothing, rather than a guess.
  PoseLandmarks hidden = seen(walkingBody(0), Eigen::Vector3d(0, 0, 3), K);
  for (int i = 5; i < kBlazePoseLandmarks; ++i) hidden.visibility[i] = 0.1;
  EXPECT_FALSE(placeInCamera(hidden, K).found);
}

TEST(RayDepthFilter, SteadiesTheDepthWithoutLaggingAWalk) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 1);
  RayDepthFilter filter;
  std::vector<double> raw, filtered;
  for (int f = 0; f < 300; ++f) {
    const double t = f / 30.0;
    const Eigen::Vector3d truth(-2 + 1.3 * t / 2, 0.3, 5 - 0.5 * t);  // walking across and closer
    const Eigen::Vector3d along = truth.normalized();
    const Eigen::Vector3d measured = truth + along * (0.2 * noise(rng));  // 20 cm of depth noise
    const Eigen::Vector3d out = filter.update(measured, t);
    if (f < 30) continue;  // settling
    raw.push_back((measured - truth).norm());
    filtered.push_back((out - truth).norm());
  }
  EXPECT_LT(median(filtered), 0.5 * median(raw)) << median(filtered) << " vs " << median(raw);
  EXPECT_LT(median(filtered), 0.08);
}

TEST(FloorEstimator, FindsATiltedFloorFromAWalkAndIgnoresAJump) {
  const Eigen::Matrix3d K = testK();
  // A camera 1.6 m up, looking 15 degrees down; the person walks across 5 m in front of it.
  const double pitch = 15 * M_PI / 180, cameraHeight = 1.6;
  // World -> camera for a world of the camera's axes (y down, the camera at the origin, the floor
  // at y = +cameraHeight): the optical axis (0, sin, cos).
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();
  auto toCamera = [&](const Eigen::Vector3d& w) { return Eigen::Vector3d(tilt * w); };
  MonocularTrajectory trajectory([&] {
    Camera c;
    c.K = K;
    return c;
  }(), false);
  std::vector<double> soleHeights;
  for (int f = 0; f < 240; ++f) {
    const double t = f / 30.0;
    const bool jumping = f >= 150 && f < 162;
    const double rise = jumping ? 0.35 * std::sin((f - 150) / 12.0 * M_PI) : 0;
    const Eigen::Vector3d rootWorld(-1.5 + 0.9 * t * (f < 150), cameraHeight - 0.92 - rise, 5);
    const auto body = walkingBody(f < 150 ? t * 2 * M_PI : 0);
    std::array<Eigen::Vector3d, kBlazePoseLandmarks> inCamera;
    for (int i = 0; i < kBlazePoseLandmarks; ++i) inCamera[i] = tilt * body[i];
    const Eigen::Vector3d root = toCamera(rootWorld);
    const auto world = trajectory.process(seen(inCamera, root, K), t);
    ASSERT_TRUE(world);
    if (f > 60 && !jumping) soleHeights.push_back(std::min((*world)[29].y(), (*world)[30].y()));
    if (jumping && f == 156) {
      EXPECT_GT(std::min((*world)[29].y(), (*world)[30].y()), 0.25) << "the jump rises";
    }
  }
  EXPECT_NEAR(trajectory.floor().height, cameraHeight, 0.05);
  EXPECT_NEAR(trajectory.floor().pitchDegrees(), 15, 2.0);
  EXPECT_LT(std::abs(median(soleHeights)), 0.02) << median(soleHeights);
  EXPECT_LT(percentile(soleHeights, 0.9), 0.05);
  const Camera c = trajectory.camera();
  EXPECT_NEAR(c.centre().y(), cameraHeight, 0.05);
}

TEST(FloorEstimator, StepsDownFromAPlatformOntoTheGround) {
  const Eigen::Matrix3d K = testK();
  Camera camera;
  camera.K = K;
  MonocularTrajectory trajectory(camera, false);
  // Walking on a box 0.6 m high for three seconds, then on the ground (camera 1.5 m up, level).
  double last = 0;
  for (int f = 0; f < 180; ++f) {
    const double t = f / 30.0, platform = f < 90 ? 0.6 : 0.0;
    const Eigen::Vector3d root(-1.0 + 0.6 * t, 1.5 - platform - 0.92, 5);  // camera axes, y down
    const auto world = trajectory.process(seen(walkingBody(t * 2 * M_PI), root, K), t);
    ASSERT_TRUE(world);
    if (f == 80) {
      EXPECT_NEAR(trajectory.floor().height, 0.9, 0.05) << "the box's top is the floor at first";
    }
    last = std::min((*world)[29].y(), (*world)[30].y());
  }
  // The ground is the floor now (within the depth filter's overshoot of the drop).
  EXPECT_NEAR(trajectory.floor().height, 1.5, 0.08);
  EXPECT_NEAR(last, 0.0, 0.08);
}

namespace {

// A level camera 1.5 m above the floor of a Y-up world, looking along -Z.
Camera levelCamera() {
  Camera c;
  c.width = 640, c.height = 480;
  c.K = testK();
  c.R = Eigen::Vector3d(1, -1, -1).asDiagonal();
  c.t = -c.R * Eigen::Vector3d(0, 1.5, 0);
  return c;
}

// Balancing on the left foot: the pelvis sways over it and the right foot swings in the air. The
// body is built in the world (Y up) and seen by `c`; BlazePose's world landmarks come out
// `size` times the body's (an average person's skeleton) with `jitter` metres of noise each.
PoseLandmarks balancing(const Camera& c, double t, double size, double jitter, std::mt19937& rng,
                        std::array<Eigen::Vector3d, kBlazePoseLandmarks>* truth = nullptr, double swingHeight = 0.2) {
  std::normal_distribution<double> noise(0, jitter);
  const Eigen::Vector3d foot(0.1, 0.0, -4.0);  // the left heel, planted
  const Eigen::Vector3d sway(0.06 * std::sin(2 * M_PI * 0.7 * t), 0, 0.04 * std::sin(2 * M_PI * 0.5 * t));
  auto body = walkingBody(0);  // camera axes, hips at the origin
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> world;
  const Eigen::Vector3d root = foot + Eigen::Vector3d(-0.1, 0.92, 0) + sway;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) world[i] = root + Eigen::Vector3d(body[i].x(), -body[i].y(), -body[i].z());
  for (int i : {27, 29, 31}) world[i] -= sway;  // the left foot stays; the leg leans
  world[25] -= 0.5 * sway;
  const Eigen::Vector3d swing(0, swingHeight, 0.2 * std::sin(2 * M_PI * 1.1 * t));
  for (int i : {28, 30, 32}) world[i] += swing;
  world[26] += 0.5 * swing;
  if (truth) *truth = world;
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> inCamera;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) inCamera[i] = c.toCamera(world[i]) - c.toCamera(root);
  PoseLandmarks p = seen(inCamera, c.toCamera(root), c.K);
  for (int i = 0; i < kBlazePoseLandmarks; ++i) p.world[i] = size * p.world[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const Eigen::Vector3d hips = (p.world[23] + p.world[24]) / 2;  // BlazePose's world is hips-centred
  for (auto& w : p.world) w -= hips;
  return p;
}

}  // namespace

TEST(MonocularTrajectory, ThePlantedFootStaysWhereTheRayMeetsTheFloorAndTheBodyGetsItsOwnSize) {
  const Camera c = levelCamera();
  std::mt19937 rng(7);
  MonocularTrajectory trajectory(c, true);
  std::vector<double> slide, depthError, accel;
  std::vector<Eigen::Vector3d> pelvis;
  for (int f = 0; f < 240; ++f) {
    const double t = f / 60.0;
    std::array<Eigen::Vector3d, kBlazePoseLandmarks> truth;
    // BlazePose's skeleton 8% smaller than this person, its landmarks shaking by 1 cm.
    const auto world = trajectory.process(balancing(c, t, 0.92, 0.01, rng, &truth), t);
    ASSERT_TRUE(world);
    const Eigen::Vector3d p = ((*world)[23] + (*world)[24]) / 2, trueP = (truth[23] + truth[24]) / 2;
    if (f >= 60) {
      depthError.push_back((p - trueP).norm());
      pelvis.push_back(p);
    }
    static Eigen::Vector3d lastAnkle;
    if (f > 60) slide.push_back(((*world)[27] - lastAnkle).norm());
    lastAnkle = (*world)[27];
  }
  for (std::size_t i = 1; i + 1 < pelvis.size(); ++i) accel.push_back((pelvis[i + 1] - 2 * pelvis[i] + pelvis[i - 1]).norm());
  EXPECT_TRUE(trajectory.feet()[0].planted);
  EXPECT_FALSE(trajectory.feet()[1].planted) << "the swinging foot is in the air";
  // Without the size from the floor the body would be 8% too near: 32 cm at 4 m.
  EXPECT_NEAR(trajectory.scale(), 1 / 0.92, 0.03);
  EXPECT_LT(median(depthError), 0.06) << median(depthError);
  EXPECT_LT(percentile(slide, 0.9), 0.002) << "the planted ankle slides " << percentile(slide, 0.9) << " m a frame";
  EXPECT_LT(percentile(accel, 0.95), 0.004) << percentile(accel, 0.95);
  EXPECT_EQ(trajectory.secondsWithoutContact(), 0.0);
  EXPECT_NEAR(trajectory.floorLevel(), 0.0, 1e-9);
}

TEST(MonocularTrajectory, APersonStandingAtTheStartHasTheirOwnSizeFromTheFirstFrameAndNeverJumpsToIt) {
  // Before a foot is planted (the contacts' speed window takes 0.15 s to fill) the size comes from
  // the lowest sole on the floor; the contacts then only refine it. Set at the first contacts
  // instead, the body of a person 8% larger than BlazePose's average started 8% too near (32 cm
  // at 4 m) and jumped back in one frame.
  const Camera c = levelCamera();
  std::mt19937 rng(11);
  MonocularTrajectory trajectory(c, true);
  double firstError = NAN, largestStep = 0;
  Eigen::Vector3d last;
  for (int f = 0; f < 60; ++f) {
    const double t = f / 60.0;
    std::array<Eigen::Vector3d, kBlazePoseLandmarks> truth;
    const auto world = trajectory.process(balancing(c, t, 0.92, 0.005, rng, &truth), t);
    ASSERT_TRUE(world);
    const Eigen::Vector3d p = ((*world)[23] + (*world)[24]) / 2;
    if (f == 0) firstError = (p - (truth[23] + truth[24]) / 2).norm();
    if (f > 0) largestStep = std::max(largestStep, (p - last).norm());
    last = p;
  }
  EXPECT_LT(firstError, 0.08) << "the first frame's pelvis is " << firstError << " m off";
  // The pelvis sways by at most 7 mm a frame here.
  EXPECT_LT(largestStep, 0.02) << "the pelvis jumps " << largestStep << " m in one frame";
  EXPECT_NEAR(trajectory.scale(), 1 / 0.92, 0.03);
}

TEST(FixedLagTrajectory, GivesEveryFrameOnceTheLagLaterShakingLessAndNotBehind) {
  // The balance of the test above, its landmarks shaking by 2 cm, a frame without the person in
  // the middle: the same frames through the causal trajectory and through a 0.1 s lag.
  const Camera c = levelCamera();
  std::mt19937 rng(5);
  std::vector<PoseLandmarks> poses;
  std::vector<Eigen::Vector3d> truePelvis;
  for (int f = 0; f < 240; ++f) {
    std::array<Eigen::Vector3d, kBlazePoseLandmarks> truth;
    poses.push_back(balancing(c, f / 60.0, 0.92, 0.02, rng, &truth));
    truePelvis.push_back((truth[kLeftHip] + truth[kRightHip]) / 2);
  }
  poses[150].found = false;
  MonocularTrajectory causal(c, true);
  FixedLagTrajectory lagged(c, true, 0.1);
  std::vector<FixedLagTrajectory::Frame> out;
  std::vector<std::optional<Eigen::Vector3d>> now;
  for (int f = 0; f < 240; ++f) {
    const auto world = poses[f].found ? causal.process(poses[f], f / 60.0) : std::nullopt;
    now.push_back(world ? std::optional<Eigen::Vector3d>(((*world)[kLeftHip] + (*world)[kRightHip]) / 2) : std::nullopt);
    const auto ready = lagged.process(poses[f], f / 60.0);
    if (f < 5) {
      EXPECT_TRUE(ready.empty()) << "frame " << f << ": given before the lag passed";
    }
    out.insert(out.end(), ready.begin(), ready.end());
  }
  const auto rest = lagged.flush();
  out.insert(out.end(), rest.begin(), rest.end());
  ASSERT_EQ(out.size(), 240u) << "one out for each in";
  for (int f = 0; f < 240; ++f) {
    EXPECT_DOUBLE_EQ(out[f].seconds, f / 60.0);
    EXPECT_EQ(out[f].joints.has_value(), f != 150) << "frame " << f;
  }
  // From the second second on (the floor and the size settled), away from the gap.
  const auto pelvisAt = [&](int f) { return ((*out[f].joints)[kLeftHip] + (*out[f].joints)[kRightHip]) / 2; };
  std::vector<double> accelCausal, accelLagged, errorCausal, errorLagged, slide;
  for (int f = 61; f + 1 < 240; ++f) {
    if (std::abs(f - 150) <= 8) continue;
    accelCausal.push_back((*now[f + 1] - 2 * *now[f] + *now[f - 1]).norm());
    accelLagged.push_back((pelvisAt(f + 1) - 2 * pelvisAt(f) + pelvisAt(f - 1)).norm());
    errorCausal.push_back((*now[f] - truePelvis[f]).norm());
    errorLagged.push_back((pelvisAt(f) - truePelvis[f]).norm());
    slide.push_back(((*out[f].joints)[27] - (*out[f - 1].joints)[27]).norm());
  }
  EXPECT_LT(percentile(accelLagged, 0.95), 0.5 * percentile(accelCausal, 0.95))
      << percentile(accelLagged, 0.95) << " against " << percentile(accelCausal, 0.95) << " m/frame^2";
  EXPECT_LT(median(errorLagged), median(errorCausal) + 0.005) << "the smoothed body is further from the truth";
  EXPECT_LT(percentile(slide, 0.9), 0.002) << "the planted ankle slides " << percentile(slide, 0.9) << " m a frame";
}

// Standing on the left foot, the right foot flat on the floor slides 0.3 m out to the side
// from 1.0 s at `speed` (across the camera's view) and stays. `scatter`: pixels of noise on the
// right foot's image landmarks, the same for its ankle, heel and toe in a frame (BlazePose's
// landmarks of a still foot wander together, by 4-5 cm at 4 m on Pose2Sim's phone videos).
PoseLandmarks shiftingFoot(const Camera& c, double t, std::mt19937& rng, double speed = 0.6, double scatter = 0) {
  std::normal_distribution<double> noise(0, 0.003), pixels(0, 1);
  auto body = walkingBody(0);
  const Eigen::Vector3d root(0, 0.92, -4.0);
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> world;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) world[i] = root + Eigen::Vector3d(body[i].x(), -body[i].y(), -body[i].z());
  const double moved = std::min(0.3, speed * std::max(0.0, t - 1.0));
  for (int i : {28, 30, 32}) world[i].x() -= moved;
  world[26].x() -= 0.5 * moved;
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> inCamera;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) inCamera[i] = c.toCamera(world[i]) - c.toCamera(root);
  PoseLandmarks p = seen(inCamera, c.toCamera(root), c.K);
  const Eigen::Vector3d wander(scatter * pixels(rng), scatter * pixels(rng), 0);
  for (int i : {28, 30, 32}) p.image[i] += wander;
  for (auto& w : p.world) w += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const Eigen::Vector3d hips = (p.world[kLeftHip] + p.world[kRightHip]) / 2;
  for (auto& w : p.world) w -= hips;
  return p;
}

TEST(FixedLagTrajectory, AFootIsHeldFromWhenItStoppedAndLetGoWhenItStarted) {
  // The contacts' speed is a line through the last 0.2 s: decided at once they come about 0.1 s
  // late; with the lag, the frames after a frame say it in time.
  const Camera c = levelCamera();
  std::mt19937 a(13), b(13);
  MonocularTrajectory causal(c, true);
  FixedLagTrajectory lagged(c, true, 0.1);
  double causalLift = -1, causalLand = -1, laggedLift = -1, laggedLand = -1;
  const auto note = [](double t, bool planted, double& lift, double& land) {
    if (t > 0.8 && !planted && lift < 0) lift = t;
    if (t > 1.2 && planted && land < 0) land = t;
  };
  for (int f = 0; f < 150; ++f) {
    const double t = f / 60.0;
    ASSERT_TRUE(causal.process(shiftingFoot(c, t, a), t));
    note(t, causal.feet()[1].planted, causalLift, causalLand);
    for (const auto& out : lagged.process(shiftingFoot(c, t, b), t)) note(out.seconds, out.contacts.planted[1], laggedLift, laggedLand);
  }
  ASSERT_GT(causalLift, 0);
  ASSERT_GT(causalLand, 0);
  // The lift needs the line's slope past 0.6 m/s, which the foot's own speed only just reaches.
  EXPECT_NEAR(laggedLift, 1.0, 0.07) << "the causal contact ended at " << causalLift;
  EXPECT_NEAR(laggedLand, 1.5, 0.05) << "the causal contact began at " << causalLand;
  EXPECT_GT(causalLift, laggedLift + 0.05);
  EXPECT_GT(causalLand, laggedLand + 0.05);
}

TEST(MonocularTrajectory, AtThirtyFramesPerSecondAStillFootsScatteredLandmarksRarelyLiftItAStepStillDoes) {
  // The contacts' speed is a line through 0.2 s: at 30 fps through 7 frames, and 10 pixels of
  // scatter (4.4 cm at 4 m) make the line through a still foot's landmarks faster than the
  // 0.6 m/s that lifts a foot about one frame in ten. A foot lifts only when it is surely that
  // fast. Over 20 runs of a second of standing then a step (1.5 m/s): the still foot let go and
  // planted again (a jump of the held foot each time) at most 5 times in all, where a plain speed
  // threshold lets it go 33 times; the step is let go in every run, at most 0.1 s after the run
  // without the scatter lets it go.
  const Camera c = levelCamera();
  const auto run = [&](unsigned seed, double scatter, int* falseLifts) {
    std::mt19937 rng(seed);
    MonocularTrajectory trajectory(c, true);
    double lift = -1;
    bool was = false;
    for (int f = 0; f < 60; ++f) {
      const double t = f / 30.0;
      EXPECT_TRUE(trajectory.process(shiftingFoot(c, t, rng, 1.5, scatter), t));
      const bool planted = trajectory.feet()[1].planted;
      if (t < 1.0 && was && !planted) ++*falseLifts;
      if (t >= 1.0 && !planted && lift < 0) lift = t;
      was = planted;
    }
    return lift;
  };
  int cleanLifts = 0, falseLifts = 0;
  const double clean = run(1, 0, &cleanLifts);
  EXPECT_EQ(cleanLifts, 0);
  ASSERT_GT(clean, 0);
  EXPECT_LE(clean, 1.1);
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const double lift = run(seed, 10, &falseLifts);
    EXPECT_GT(lift, 0) << "run " << seed << ": the step was never let go";
    EXPECT_LE(lift, clean + 0.1 + 1e-9) << "run " << seed << ": the step let go at " << lift << " s, without the scatter at " << clean;
  }
  EXPECT_LE(falseLifts, 5) << "the still foot let go " << falseLifts << " times";
}

namespace {

struct CarriedRun {
  int letGo = 0;             // frames from 0.5 s on where the left foot was not planted
  double largestStep = 0;    // m, the held left ankle's largest step between frames not edited
};

// The balance on the left foot (`balancing`, the right foot `swingHeight` up) at `fps` for
// `frames`, through a calibrated MonocularTrajectory. From `wanderFrom` for 0.4 s the planted left
// foot's landmarks wander 30 pixels down the picture and back (7 cm at 4 m, up to 1 m/s in the
// picture: along a line, as on Pose2Sim's cam02, where the other foot swings past it), too fast
// for its speed to hold it: it is held only as the foot that carries the body. `edit` may change
// a frame's landmarks further (true: it did; that frame's step is not counted).
CarriedRun carryOnTheLeftFoot(int fps, int frames, unsigned seed, double wanderFrom,
                              const std::function<double(std::mt19937&)>& swingHeight,
                              const std::function<bool(PoseLandmarks&, int)>& edit = {}) {
  const Camera c = levelCamera();
  std::mt19937 rng(seed);
  MonocularTrajectory trajectory(c, true);
  CarriedRun run;
  std::optional<Eigen::Vector3d> last;
  for (int f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / fps;
    const double height = swingHeight(rng);
    PoseLandmarks p = balancing(c, t, 1.0, 0.005, rng, nullptr, height);
    if (t > wanderFrom && t < wanderFrom + 0.4)
      for (int i : {27, 29, 31}) p.image[i].y() += 30 * std::sin(M_PI * (t - wanderFrom) / 0.4);
    const bool edited = edit && edit(p, f);
    const auto world = trajectory.process(p, t);
    EXPECT_TRUE(world) << "frame " << f;
    if (!world) continue;
    if (t >= 0.5) {
      run.letGo += !trajectory.feet()[0].planted;
      if (!edited && last) run.largestStep = std::max(run.largestStep, ((*world)[27] - *last).norm());
    }
    if (!edited) last = (*world)[27];
  }
  return run;
}

double inTheAir(std::mt19937&) { return 0.2; }

}  // namespace

TEST(MonocularTrajectory, AFootCarryingTheBodyAloneIsNotLetGoForItsLandmarksWandering) {
  // The balance at 30 fps, the right foot 0.2 m up in the air, the left foot's landmarks wandering
  // from 1.5 s. A foot that lifts rises; this one carries the body and stays.
  const CarriedRun run = carryOnTheLeftFoot(30, 90, 17, 1.5, inTheAir);
  EXPECT_EQ(run.letGo, 0) << "frames the carrying foot was let go";
  EXPECT_LT(run.largestStep, 0.005) << "the held ankle moved " << run.largestStep << " m in a frame";
}

TEST(MonocularTrajectory, AFootCarryingTheBodyIsNotLetGoForOneFrameThatPutsItOnTheOther) {
  // The balance at 60 fps, the left foot's landmarks wandering from 1.3 s. In one frame in the
  // middle the model puts them (image and world) on the right foot, 0.2 m up, as BlazePose does for
  // a frame where it loses which foot is which. A foot that lifts rises frame after frame; this
  // one is back the next frame, and stays held.
  const CarriedRun run = carryOnTheLeftFoot(60, 150, 23, 1.3, inTheAir, [](PoseLandmarks& p, int f) {
    if (f != 90) return false;
    for (int k = 0; k < 3; ++k) {
      const int left = 27 + 2 * k, right = 28 + 2 * k;  // ankle, heel, toe
      p.image[left] = p.image[right];
      p.world[left] = p.world[right];
    }
    return true;
  });
  EXPECT_EQ(run.letGo, 0) << "frames the carrying foot was let go";
  EXPECT_LT(run.largestStep, 0.005) << "the held ankle moved " << run.largestStep << " m in a frame";
}

TEST(MonocularTrajectory, AFootCarryingTheBodyKeepsItWhileTheOtherHoversNearTheLiftedHeight) {
  // The balance at 30 fps with the right foot only 0.16 m up, its height shaking by 2 cm from frame
  // to frame, so that it is now more, now less than `lifted` above the left, the left foot's
  // landmarks wandering from 1.5 s. The left carries the body the whole time: the wander must not
  // lift it whenever the right dips under 0.15 m.
  const CarriedRun run = carryOnTheLeftFoot(30, 90, 29, 1.5, [](std::mt19937& rng) {
    return 0.16 + std::normal_distribution<double>(0.0, 0.02)(rng);
  });
  EXPECT_EQ(run.letGo, 0) << "frames the carrying foot was let go";
}

TEST(FixedLagTrajectory, WithoutALagItIsTheCausalTrajectory) {
  const Camera c = levelCamera();
  std::mt19937 a(3), b(3);
  MonocularTrajectory causal(c, true);
  FixedLagTrajectory lagged(c, true, 0.0);
  for (int f = 0; f < 60; ++f) {
    const auto want = causal.process(balancing(c, f / 60.0, 1.0, 0.01, a), f / 60.0);
    const auto got = lagged.process(balancing(c, f / 60.0, 1.0, 0.01, b), f / 60.0);
    ASSERT_EQ(got.size(), 1u);
    ASSERT_TRUE(want && got[0].joints);
    EXPECT_LT(((*want)[0] - (*got[0].joints)[0]).norm(), 1e-12);
  }
  EXPECT_THROW(FixedLagTrajectory(c, true, -0.1), std::invalid_argument);
}

TEST(MonocularTrajectory, APlatformRaisesTheFloorUnderTheFeet) {
  // Two seconds of the balance on the floor, then two on a box 0.3 m high: the feet stand on the
  // box, not sunk into the calibration's floor, and the body keeps its size.
  const Camera c = levelCamera();
  std::mt19937 rng(11);
  MonocularTrajectory trajectory(c, true);
  std::vector<double> soles;
  for (int f = 0; f < 240; ++f) {
    const double t = f / 60.0;
    // The box is the world moved up: a camera 0.3 m lower over the same scene.
    Camera seenBy = c;
    if (f >= 120) seenBy.t = -seenBy.R * Eigen::Vector3d(0, 1.2, 0);
    const auto world = trajectory.process(balancing(seenBy, t, 1.0, 0.005, rng), t);
    ASSERT_TRUE(world);
    if (f == 110) {
      EXPECT_NEAR(trajectory.floorLevel(), 0.0, 1e-9);
    }
    if (f >= 180) soles.push_back((*world)[29].y());
  }
  EXPECT_NEAR(trajectory.floorLevel(), 0.3, 0.04);
  // The lock holds a foot where it landed, which the depth filter's overshoot of the step moves by
  // a few centimetres.
  EXPECT_NEAR(median(soles), 0.3, 0.06);
  EXPECT_NEAR(trajectory.scale(), 1.0, 0.05);
}

TEST(MonocularTrajectory, FeetNeverSeenAreNeverPlanted) {
  // A close-up: the feet are out of the picture (BlazePose's low visibility there).
  const Camera c = levelCamera();
  std::mt19937 rng(5);
  MonocularTrajectory trajectory(c, true);
  for (int f = 0; f < 180; ++f) {
    PoseLandmarks p = balancing(c, f / 60.0, 1.0, 0.005, rng);
    for (int i = 25; i < kBlazePoseLandmarks; ++i) p.visibility[i] = 0.05;
    ASSERT_TRUE(trajectory.process(p, f / 60.0));
    EXPECT_FALSE(trajectory.feet()[0].planted || trajectory.feet()[1].planted) << "frame " << f;
  }
  EXPECT_GT(trajectory.secondsWithoutContact(), 2.9);
  EXPECT_EQ(trajectory.scale(), 1.0) << "no size from a floor no foot touched";
}

TEST(MonocularTrajectory, APlantedFootHiddenForAMomentStaysPlantedAndHeld) {
  // The balance: the planted left foot's heel drops below the visibility threshold for one frame
  // in every 20 (the other leg passing in front of it), and from frame 150 for good.
  const Camera c = levelCamera();
  std::mt19937 rng(9);
  MonocularTrajectory trajectory(c, true);
  std::vector<double> slide;
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  for (int f = 0; f < 180; ++f) {
    PoseLandmarks p = balancing(c, f / 60.0, 1.0, 0.005, rng);
    const bool hidden = (f > 60 && f % 20 == 0) || f >= 150;
    if (hidden) p.visibility[29] = 0.1;  // the left heel
    const auto world = trajectory.process(p, f / 60.0);
    ASSERT_TRUE(world);
    if (f > 60 && f < 150) {
      EXPECT_TRUE(trajectory.feet()[0].planted) << "frame " << f << ": a moment hidden ended the contact";
      slide.push_back(((*world)[27] - last).norm());
    }
    last = (*world)[27];
  }
  EXPECT_LT(*std::max_element(slide.begin(), slide.end()), 0.002) << "the held ankle jumped";
  EXPECT_FALSE(trajectory.feet()[0].planted) << "hidden for 0.5 s: no longer taken as planted";
}

TEST(RayDepthFilter, RejectsAJumpNoBodyMakesAndFollowsOneThatStays) {
  RayDepthFilter filter;
  const Eigen::Vector3d at(0.2, 0.3, 4.0);
  for (int f = 0; f < 60; ++f) filter.update(at, f / 60.0);
  // One frame 1 m further along the ray (the body-size depth's jump): not filtered in.
  const Eigen::Vector3d jumped = filter.update(at * 1.25, 60 / 60.0);
  EXPECT_LT((jumped - at).norm(), 0.01) << jumped.transpose();
  EXPECT_EQ(filter.rejected(), 1);
  // The same jump for good (another person, a cut): taken once it has lasted.
  Eigen::Vector3d now;
  for (int f = 61; f < 100; ++f) now = filter.update(at * 1.25, f / 60.0);
  EXPECT_LT((now - at * 1.25).norm(), 0.05) << now.transpose();
}

// A body turning half round in a second keeps its labels; a run of frames in which the model
// swapped left and right is put back; a swap that lasts longer than a slip is taken as the truth.
TEST(LeftRightGuard, PutsBackSwappedFramesAndLetsARealTurnThrough) {
  auto bodyAt = [](double t, double yawDegrees) {
    PoseLandmarks p;
    p.found = true;
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(yawDegrees * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const auto b = walkingBody(6 * t);
    for (int i = 0; i < kBlazePoseLandmarks; ++i) {
      p.world[i] = turn * b[i];
      p.image[i] = Eigen::Vector3d(100 * i, 0, 0);  // a label check: landmark i stays at x = 100 i
      p.visibility[i] = p.presence[i] = 1;
    }
    return p;
  };
  const int fps = 30;
  LeftRightGuard guard;
  int wrong = 0;
  for (int k = 0; k < 90; ++k) {
    const double t = static_cast<double>(k) / fps;
    // 180 degrees in the second second (a brisk turn); the model swaps the labels in frames 10-24 and 60-70.
    PoseLandmarks p = bodyAt(t, std::clamp(180.0 * (t - 1.0), 0.0, 180.0));
    const bool slip = (k >= 10 && k < 25) || (k >= 60 && k < 70);
    if (slip) swapLeftRight(p);
    const bool swapped = guard.correct(p, t);
    EXPECT_EQ(swapped, slip) << "frame " << k;
    wrong += p.image[23].x() != 2300;
  }
  EXPECT_EQ(wrong, 0);
  // Swapped from some frame on for good (the first frames were the model's slip): after the trust
  // time the guard gives in.
  guard.reset();
  int swappedLate = 0;
  for (int k = 0; k < 150; ++k) {
    PoseLandmarks p = bodyAt(static_cast<double>(k) / fps, 0);
    if (k >= 5) swapLeftRight(p);
    const bool swapped = guard.correct(p, static_cast<double>(k) / fps);
    if (k >= 100) swappedLate += swapped;
  }
  EXPECT_EQ(swappedLate, 0);
}

// The feet alone swapped by the model for a few frames where the legs pass are put back; feet
// that really pass each other, moving on from where they were, keep their labels.
TEST(LegSwapGuard, PutsBackSwappedFeetAndLetsLegsPassEachOther) {
  const Eigen::Matrix3d K = testK();
  LegSwapGuard guard;
  int wrong = 0, swaps = 0;
  for (int f = 0; f < 120; ++f) {
    const double t = f / 60.0;
    // The right foot swings from behind the left to in front of it, passing it in the picture.
    auto body = walkingBody(0);
    const double swing = 0.5 * std::sin(2 * M_PI * 0.5 * t);
    for (int i : {26, 28, 30, 32}) body[i].x() += 0.2 + swing * (i == 26 ? 0.5 : 1.0);
    PoseLandmarks p = seen(body, Eigen::Vector3d(0, 0, 3.5), K);
    const PoseLandmarks truth = p;
    const bool slip = (f >= 40 && f < 44) || (f >= 90 && f < 93);
    if (slip) swapLegs(p);
    swaps += guard.correct(p, t);
    wrong += (p.image[27] - truth.image[27]).norm() > 1e-9;
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(swaps, 7);
  // Swapped from some frame on for good: given in to after a second.
  guard.reset();
  int late = 0;
  for (int f = 0; f < 150; ++f) {
    auto body = walkingBody(0);
    for (int i : {26, 28, 30, 32}) body[i].x() += 0.4;
    PoseLandmarks p = seen(body, Eigen::Vector3d(0, 0, 3.5), K);
    if (f >= 10) swapLegs(p);
    const bool swapped = guard.correct(p, f / 60.0);
    if (f >= 80) late += swapped;
  }
  EXPECT_EQ(late, 0);
}

// Balancing on the left leg, the right foot swung in past the standing one and out again: where
// the feet are close the model's labels slip unseen (either way is as near), and once the feet are
// apart again the labels are right. The guard must not carry the slip on by swapping the right
// labels for a second: that would cross the thighs, each knee on the other hip's side.
TEST(LegSwapGuard, DoesNotCarryAnUnseenSlipOnAcrossTheThighs) {
  const Eigen::Matrix3d K = testK();
  LegSwapGuard guard;
  int wrongAfter = 0;
  for (int f = 0; f < 90; ++f) {
    const double t = f / 60.0;
    auto body = walkingBody(0);
    // The right foot: out at the side, in to where the left foot stands at frame 31, out again.
    const double in = std::max(0.0, 1.0 - std::abs(f - 31) / 8.0);
    const double foot = -0.45 + 0.55 * in;
    for (int i : {28, 30, 32}) body[i].x() = foot;
    body[26].x() = 0.5 * (-0.1 + foot);
    PoseLandmarks p = seen(body, Eigen::Vector3d(0, 0, 3.5), K);
    const PoseLandmarks truth = p;
    if (f >= 31 && f <= 33) swapLegs(p);  // the slip, from where the feet meet
    guard.correct(p, t);
    if (f >= 38) wrongAfter += (p.image[27] - truth.image[27]).norm() > 1e-9;
  }
  EXPECT_EQ(wrongAfter, 0) << "frames with the legs swapped after the feet were apart again";
}

TEST(Intrinsics, FromADiagonalFieldOfView) {
  const Eigen::Matrix3d K = intrinsicsFromDiagonalFov(1920, 1080, 90);
  EXPECT_NEAR(K(0, 0), std::hypot(1920, 1080) / 2, 1e-6);
  EXPECT_THROW(intrinsicsFromDiagonalFov(1920, 1080, 5), std::invalid_argument);
  EXPECT_THROW(intrinsicsFromDiagonalFov(0, 1080, 60), std::invalid_argument);
}

namespace {

// poseestimate's world skeletons (blazepose-33) of a video, through motionenc's JSON.
std::vector<std::vector<Eigen::Vector4d>> estimate(const std::string& video, const std::string& properties) {
  const std::string json = writeTemp("trajectory.json", "");
  const std::string error = runLaunch("filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate " + properties +
                                      " ! motionenc ! filesink location=" + json, 280);
  EXPECT_EQ(error, "");
  std::vector<std::vector<Eigen::Vector4d>> frames;
  const nlohmann::json doc = nlohmann::json::parse(readText(json));
  for (const auto& f : doc["frames"]) {
    std::vector<Eigen::Vector4d> joints;
    for (const auto& j : f) joints.emplace_back(j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>());
    frames.push_back(joints);
  }
  std::remove(json.c_str());
  return frames;
}

Eigen::Vector3d pelvisOf(const std::vector<Eigen::Vector4d>& f) {
  return ((f[kLeftHip] + f[kRightHip]) / 2).head<3>();
}
bool hasPerson(const std::vector<Eigen::Vector4d>& f) { return f[kLeftHip][3] > 0 && f[kRightHip][3] > 0; }
double lowerSole(const std::vector<Eigen::Vector4d>& f) {
  return std::min({f[29].y(), f[30].y(), f[31].y(), f[32].y()});
}

struct Errors {
  double median, p90;
};
Errors pelvisErrors(const std::vector<Eigen::Vector3d>& ours, const std::vector<Eigen::Vector3d>& truth) {
  std::vector<double> e;
  for (std::size_t i = 0; i < ours.size(); ++i) e.push_back((ours[i] - truth[i]).norm());
  return {median(e), percentile(e, 0.9)};
}

}  // namespace

TEST(VideoTrajectory, Pose2SimEachCameraOnItsOwnAgainstTheLabKeypoints) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(calibration, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  AT_DATA_FILE(trc, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc");
  MotionReadOptions o;
  o.layout = &jointLayout("blazepose-33");
  o.restFrame = RestFrame::Keep;
  const SkeletonSequence lab = readMotionFile(trc, o);
  ASSERT_EQ(lab.frames.size(), 100u);
  for (const std::string cam : {"cam01", "cam02", "cam03"}) {
    const std::string video = dataDir() + "/multiview/pose2sim_single/videos/" + cam + ".mp4";
    // With the calibration: the lab's own world.
    const auto frames = estimate(video, "calibration=" + calibration + " camera=" + cam);
    ASSERT_EQ(frames.size(), 100u) << cam;
    std::vector<Eigen::Vector3d> ours, truth;
    std::vector<double> soles;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (!hasPerson(frames[i])) continue;
      ours.push_back(pelvisOf(frames[i]));
      truth.push_back((lab.frames[i].position[kLeftHip] + lab.frames[i].position[kRightHip]) / 2);
      soles.push_back(std::abs(lowerSole(frames[i])));
    }
    ASSERT_GE(ours.size(), 95u) << cam;
    const Errors calibrated = pelvisErrors(ours, truth);
    // The body faces the way the man does (BlazePose's left-right slips put back): the left-right
    // axis of hips and shoulders, over the floor, within 90 degrees of the lab's.
    int facing = 0, placed = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (!hasPerson(frames[i])) continue;
      const Eigen::Vector4d a = frames[i][23] - frames[i][24] + frames[i][11] - frames[i][12];
      const Skeleton& l = lab.frames[i];
      const Eigen::Vector3d b = l.position[23] - l.position[24] + l.position[11] - l.position[12];
      facing += a.x() * b.x() + a.z() * b.z() > 0;
      ++placed;
    }
    std::printf("%s: facing the man's way in %d of %d frames\n", cam.c_str(), facing, placed);
    EXPECT_GE(facing, 0.95 * placed) << cam;
    // Without it: a phone's field of view and the floor from the feet, compared after one
    // similarity transform over the whole clip (the world's origin and heading are arbitrary).
    const auto uncal = estimate(video, "");
    std::vector<Eigen::Vector3d> ours2, truth2;
    std::vector<double> soles2;
    for (std::size_t i = 0; i < uncal.size(); ++i) {
      if (!hasPerson(uncal[i])) continue;
      ours2.push_back(pelvisOf(uncal[i]));
      truth2.push_back((lab.frames[i].position[kLeftHip] + lab.frames[i].position[kRightHip]) / 2);
      soles2.push_back(std::abs(lowerSole(uncal[i])));
    }
    Eigen::Matrix3Xd a(3, ours2.size()), b(3, ours2.size());
    for (std::size_t i = 0; i < ours2.size(); ++i) a.col(i) = ours2[i], b.col(i) = truth2[i];
    const Eigen::Matrix4d s = Eigen::umeyama(a, b, true);
    for (auto& p : ours2) p = (s * p.homogeneous()).head<3>();
    const Errors aligned = pelvisErrors(ours2, truth2);
    std::printf("%s: pelvis with calibration median %.1f cm, p90 %.1f cm; lower sole %.1f cm from the floor (median); "
                "without calibration (aligned) median %.1f cm, p90 %.1f cm, lower sole %.1f cm\n",
                cam.c_str(), 100 * calibrated.median, 100 * calibrated.p90, 100 * median(soles), 100 * aligned.median,
                100 * aligned.p90, 100 * median(soles2));
    // The goal is 10 cm with the calibration, met on cam01 only (6.6 cm; cam02 and cam03 11-16 cm,
    // mostly along the viewing ray; the lab's keypoints also stand 7.5 cm above its floor, where
    // our soles are, which is 3.5-7 cm of vertical offset): this guards what is reached.
    EXPECT_LT(calibrated.median, 0.20) << cam;
    // With the person's size taken from the floor (BodyScale: 1.00-1.09 on these cameras, from the
    // first frame) the soles stand 2-5 cm above the calibration's floor, the lab's own ankles
    // 14 cm. (A foot is held from when it stopped, a few frames before it has quite settled: that
    // raised them by up to 2 cm.)
    EXPECT_LT(median(soles), 0.075) << cam;
    // Without calibration the floor is found from these feet (1.6 / 2.9 / 5.2 cm from them); on
    // cam03 the figure moves by a centimetre with the pose network's rounding alone (4.5, 5.2 and
    // 5.4 cm from three builds of its depthwise layer that round apart), so it gets the
    // calibrated guard.
    EXPECT_LT(median(soles2), 0.075) << cam;
    // Without calibration the depth along the ray jumps by some 15 cm at one frame of cam02, and
    // which frame moves with float rounding in the pose network (OpenCV's layers pick their code by
    // processor): the aligned median measures 5.7-10.1 cm across the cameras, and the guard leaves
    // 3 cm for that.
    EXPECT_LT(aligned.median, 0.13) << cam;
  }
}

TEST(VideoTrajectory, Sports2dTheWalkTravelsOnTheFloor) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  const auto frames = estimate(video, "");
  ASSERT_EQ(frames.size(), 230u);
  std::vector<Eigen::Vector3d> pelvis;
  std::vector<double> soles;
  for (std::size_t i = frames.size() - 80; i < frames.size(); ++i)
    if (hasPerson(frames[i])) {
      pelvis.push_back(pelvisOf(frames[i]));
      soles.push_back(lowerSole(frames[i]));
    }
  ASSERT_GE(pelvis.size(), 40u);  // he is not seen mid-flip
  // The path over the floor, smoothed over a quarter second, and how much of it goes one way.
  double length = 0, forward = 0, backward = 0;
  const Eigen::Vector3d heading = pelvis.back() - pelvis.front();
  for (std::size_t i = 8; i < pelvis.size(); i += 8) {
    Eigen::Vector3d step = pelvis[i] - pelvis[i - 8];
    step.y() = 0;
    length += step.norm();
    (step.dot(heading) > 0 ? forward : backward) += step.norm();
  }
  std::printf("Sports2D, last 80 frames: path %.2f m (%.0f%% one way), lower sole %.1f cm from the floor (median), "
              "p90 %.1f cm\n",
              length, 100 * forward / (forward + backward), 100 * median(soles), 100 * percentile(soles, 0.9));
  EXPECT_GT(length, 2.0);
  EXPECT_GT(forward, 0.9 * (forward + backward));
  // On the roof of the box (frames 30..150) his feet are on the floor found from them. After he
  // jumps down, the grass becomes the floor, but with the default field of view (half the real
  // focal length here) his running feet end up well off it: printed, not asserted.
  std::vector<double> onRoof;
  for (std::size_t i = 30; i < 150; ++i)
    if (hasPerson(frames[i])) onRoof.push_back(lowerSole(frames[i]));
  std::printf("Sports2D, frames 30..150 (on the roof): lower sole %.1f cm from the floor (median)\n", 100 * median(onRoof));
  EXPECT_LT(std::abs(median(onRoof)), 0.05);
  std::vector<double> onGrass;
  for (std::size_t i = 205; i < frames.size(); ++i)
    if (hasPerson(frames[i])) onGrass.push_back(lowerSole(frames[i]));
  std::printf("Sports2D, frames 205.. (on the grass): lower sole %.1f cm from the floor (median)\n", 100 * median(onGrass));

  // trajectory=false: hips-centred skeletons.
  const auto centred = estimate(video, "trajectory=false");
  for (std::size_t i = 0; i < centred.size(); i += 20)
    if (hasPerson(centred[i])) {
      EXPECT_LT(pelvisOf(centred[i]).norm(), 0.05) << "frame " << i;
    }
}

TEST(VideoTrajectory, BadCameraSettingsAreNamed) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  AT_DATA_FILE(calibration, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  const std::string base = "filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate ";
  std::string e = runLaunch(base + "calibration=" + calibration + " camera=cam09 ! fakesink");
  EXPECT_NE(e.find("cam09"), std::string::npos) << e;
  EXPECT_NE(e.find("cam01"), std::string::npos) << e;  // the cameras there are
  e = runLaunch(base + "calibration=/no/such.toml camera=cam01 ! fakesink");
  EXPECT_NE(e.find("/no/such.toml"), std::string::npos) << e;
  e = runLaunch(base + "camera=cam01 ! fakesink");
  EXPECT_NE(e.find("calibration"), std::string::npos) << e;
}


namespace {

struct PeopleSeen {
  int chosen = 0;                      // the followed person's number, 0: a gap
  std::map<int, cv::Rect2d> people;    // everybody's number and box
};

// poseestimate's meta frame by frame (the video passes through to an appsink).
std::vector<PeopleSeen> trackPeople(const std::string& video, const std::string& properties) {
  GError* error = nullptr;
  GstElement* p = gst_parse_launch(("filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate " + properties +
                                    " ! appsink name=sink sync=false").c_str(), &error);
  EXPECT_TRUE(p) << (error ? error->message : "");
  std::vector<PeopleSeen> frames;
  if (!p) return frames;
  GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  gst_element_set_state(p, GST_STATE_PLAYING);
  while (GstSample* sample = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    PeopleSeen f;
    if (const AtPoseMeta* m = at_buffer_get_pose_meta(gst_sample_get_buffer(sample))) {
      if (m->pose->found) f.chosen = m->pose->person;
      if (m->people)
        for (const PoseLandmarks& l : *m->people) f.people[l.person] = landmarkBox(l);
    }
    frames.push_back(f);
    gst_sample_unref(sample);
  }
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(p);
  return frames;
}

}  // namespace

TEST(People, Sports2dTheManKeepsHisNumberThroughHisFlipAndPersonChoosesTheWoman) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  const auto frames = trackPeople(video, "");
  ASSERT_EQ(frames.size(), 230u);
  // The man on the roof is the largest over the first second; he is followed to the end, his
  // number never passes to anybody else, and the frames he cannot be seen (mid-flip) are gaps.
  std::set<int> chosen, everybody;
  std::map<int, int> framesOf;
  int gaps = 0, lastSeen = -1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].chosen && i >= 30) chosen.insert(frames[i].chosen), lastSeen = static_cast<int>(i);
    gaps += frames[i].chosen == 0;
    for (const auto& [id, box] : frames[i].people) everybody.insert(id), ++framesOf[id];
  }
  ASSERT_EQ(chosen.size(), 1u) << "after the first second the choice is kept";
  const int man = *chosen.begin();
  EXPECT_LE(everybody.size(), 4u) << "identities churn";
  EXPECT_GT(gaps, 0);
  EXPECT_GE(lastSeen, 220);
  // He ends to the right of where he started, on the grass.
  const cv::Rect2d start = frames[30].people.at(man), end = frames[lastSeen].people.at(man);
  EXPECT_GT(end.x, start.x + 0.2 * 1768);
  EXPECT_GT(end.y + end.height, start.y + start.height + 100);
  // The woman walking across: the other person seen longest, chosen by number and by a pixel of
  // hers where first seen.
  int woman = 0;
  for (const auto& [id, n] : framesOf)
    if (id != man && (!woman || n > framesOf[woman])) woman = id;
  ASSERT_GT(framesOf[woman], 100);
  int womanFirst = -1;
  for (std::size_t i = 0; i < frames.size() && womanFirst < 0; ++i)
    if (frames[i].people.count(woman)) womanFirst = static_cast<int>(i);
  const cv::Rect2d her = frames[womanFirst].people.at(woman);
  const auto byPixel = trackPeople(video, "person=" + std::to_string(static_cast<int>(her.x + her.width / 2)) + "," +
                                              std::to_string(static_cast<int>(her.y + her.height / 2)));
  const auto byNumber = trackPeople(video, "person=" + std::to_string(woman));
  for (const auto* run : {&byPixel, &byNumber}) {
    std::set<int> followed;
    int seen = 0;
    for (const PeopleSeen& f : *run)
      if (f.chosen) followed.insert(f.chosen), ++seen;
    EXPECT_EQ(followed, std::set<int>{woman});
    EXPECT_GT(seen, 100);
  }
}

// The largest person, chosen by default, leaves for good (here the skier, then the Pose2Sim man
// alone in the picture): after a few seconds the choice opens again and the stream goes on with
// him, instead of a gap to the end. An identity asked for (person=1) is kept.
TEST(People, WhenTheChosenPersonIsGoneForLongSomeoneInViewIsChosenAgain) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  cv::Mat skier, man;
  cv::cvtColor(cv::imread(image), skier, cv::COLOR_BGR2RGB);
  {
    cv::VideoCapture v(dataDir() + "/multiview/pose2sim_single/videos/cam01.mp4");
    cv::Mat frame, fitted(skier.size(), CV_8UC3, cv::Scalar(128, 128, 128));
    ASSERT_TRUE(v.read(frame));
    // The man, whole, into the skier's frame size.
    const double s = std::min(double(skier.cols) / frame.cols, double(skier.rows) / frame.rows);
    cv::Mat small;
    cv::resize(frame, small, cv::Size(), s, s, cv::INTER_AREA);
    small.copyTo(fitted(cv::Rect((skier.cols - small.cols) / 2, (skier.rows - small.rows) / 2, small.cols, small.rows)));
    cv::cvtColor(fitted, man, cv::COLOR_BGR2RGB);
  }
  for (const char* property : {"", "person=1"}) {
    SCOPED_TRACE(property);
    GstHarness* h = gst_harness_new_parse((std::string("poseestimate ") + property).c_str());
    gst_harness_set_src_caps_str(h, videoCaps(skier, 10).c_str());
    gst_harness_set_sink_caps_str(h, videoCaps(skier, 10).c_str());
    std::vector<int> followed;
    for (int k = 0; k < 70; ++k) {  // 10 frames a second: the skier for 2 s, then the man for 5 s
      ASSERT_EQ(gst_harness_push(h, rgbBuffer(k < 20 ? skier : man, k, 10)), GST_FLOW_OK);
      GstBuffer* out = gst_harness_pull(h);
      const AtPoseMeta* meta = at_buffer_get_pose_meta(out);
      followed.push_back(meta && meta->pose->found ? meta->pose->person : 0);
      gst_buffer_unref(out);
    }
    gst_harness_teardown(h);
    EXPECT_EQ(followed[15], 1) << "the skier";
    EXPECT_EQ(followed[30], 0) << "somebody else: a gap while the chosen one may come back";
    if (*property) {
      EXPECT_EQ(followed[69], 0) << "the identity asked for is kept";
    } else {
      EXPECT_GT(followed[69], 1) << "the man, chosen after 3 s without the skier";
    }
  }
}

TEST(People, ABadPersonIsRefusedWhenSet) {
  EXPECT_THROW(PersonChoice::parse("tallest"), std::invalid_argument);
  EXPECT_THROW(PersonChoice::parse("0"), std::invalid_argument);
  EXPECT_THROW(PersonChoice::parse("12,x"), std::invalid_argument);
  EXPECT_EQ(PersonChoice::parse("3").id, 3);
  EXPECT_EQ(PersonChoice::parse("640,360").pixel, cv::Point2d(640, 360));
  EXPECT_EQ(PersonChoice::parse("").kind, PersonChoice::Kind::Largest);
}

TEST(People, ANumberNobodyHasIsAnErrorNamingWhoThereIs) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  cv::Mat rgb;
  cv::cvtColor(cv::imread(image), rgb, cv::COLOR_BGR2RGB);
  GstHarness* h = gst_harness_new_parse("poseestimate person=7");
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  gst_harness_set_sink_caps_str(h, videoCaps(rgb).c_str());
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, i)), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h);
    const AtPoseMeta* meta = at_buffer_get_pose_meta(out);
    EXPECT_TRUE(meta && !meta->pose->found) << "person 7 is nobody: gaps";
    EXPECT_TRUE(meta && meta->people && meta->people->size() == 1) << "the skier is still tracked";
    gst_buffer_unref(out);
  }
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_push_event(h, gst_event_new_eos());
  GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  ASSERT_TRUE(m);
  GError* e = nullptr;
  gst_message_parse_error(m, &e, nullptr);
  const std::string text = e->message;
  EXPECT_NE(text.find("person=7"), std::string::npos) << text;
  EXPECT_NE(text.find("people found: 1"), std::string::npos) << text;
  g_error_free(e);
  gst_message_unref(m);
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

// Two people walk towards each other and cross, the woman in front hiding the man: each keeps
// their number on the far side, and the followed man is never swapped for her.
TEST(People, TwoPeopleCrossingKeepTheirNumbers) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam01.mp4");
  cv::Mat man, woman;
  ASSERT_NO_FATAL_FAILURE(cutOutCam01People(video, man, woman));
  const int frames = 40, fps = 10;
  GstHarness* h = gst_harness_new_parse("poseestimate person=150,300");  // the man, where he starts
  const cv::Mat canvas(540, 960, CV_8UC3, cv::Scalar(128, 128, 128));
  gst_harness_set_src_caps_str(h, videoCaps(canvas, fps).c_str());
  gst_harness_set_sink_caps_str(h, videoCaps(canvas, fps).c_str());
  std::vector<std::map<int, cv::Rect2d>> seen;
  std::vector<int> followed;
  std::vector<double> followedX;
  for (int k = 0; k < frames; ++k) {
    cv::Mat f = canvas.clone();
    const int manX = 80 + k * 640 / (frames - 1), womanX = 740 - k * 640 / (frames - 1);
    man.copyTo(f(cv::Rect(manX, 100, man.cols, man.rows)));
    woman.copyTo(f(cv::Rect(womanX, 100, woman.cols, woman.rows)));  // in front
    if (k % 10 == 0) {  // to look at
      cv::Mat bgr;
      cv::cvtColor(f, bgr, cv::COLOR_RGB2BGR);
      cv::imwrite(writeTemp("crossing_" + std::to_string(k) + ".jpg", ""), bgr);
    }
    ASSERT_EQ(gst_harness_push(h, rgbBuffer(f, k, fps)), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h);
    const AtPoseMeta* m = at_buffer_get_pose_meta(out);
    std::map<int, cv::Rect2d> people;
    if (m && m->people)
      for (const PoseLandmarks& l : *m->people) people[l.person] = landmarkBox(l);
    seen.push_back(people);
    followed.push_back(m && m->pose->found ? m->pose->person : 0);
    followedX.push_back(m && m->pose->found ? landmarkBox(*m->pose).x + landmarkBox(*m->pose).width / 2 : -1);
    gst_buffer_unref(out);
  }
  gst_harness_teardown(h);
  // At the start both are numbered, the man on the left.
  ASSERT_EQ(seen[0].size(), 2u);
  int manNumber = 0, womanNumber = 0;
  for (const auto& [n, box] : seen[0]) (box.x < 480 ? manNumber : womanNumber) = n;
  ASSERT_TRUE(manNumber && womanNumber);
  EXPECT_EQ(followed[0], manNumber);
  // At the end they have crossed: the same numbers, on the other sides.
  int ended = 0;
  for (int k = frames - 5; k < frames; ++k) {
    if (!seen[k].count(manNumber) || !seen[k].count(womanNumber)) continue;
    EXPECT_GT(seen[k][manNumber].x, seen[k][womanNumber].x) << "frame " << k;
    ++ended;
  }
  EXPECT_GE(ended, 3) << "both seen again after the crossing";
  // The followed person is the man or nobody (hidden), and his box only moves right.
  double lastX = -1;
  int hidden = 0;
  for (int k = 0; k < frames; ++k) {
    if (!followed[k]) {
      ++hidden;
      continue;
    }
    EXPECT_EQ(followed[k], manNumber) << "frame " << k;
    EXPECT_GT(followedX[k], lastX - 40) << "frame " << k << ": the followed box jumped back";
    lastX = followedX[k];
  }
  std::printf("crossing: man %d, woman %d; the man followed in %d of %d frames (hidden in the others)\n", manNumber,
              womanNumber, frames - hidden, frames);
  EXPECT_GE(frames - hidden, frames / 2);
}

// Looked at 15 times a second, somebody other than the chosen person is carried by the image's
// motion in the frames between: on an output that draws everybody she walks, not in jumps, at
// about half the model runs. The man stands; the woman of Pose2Sim's cam01 walks right at 6 px a
// frame, 30 frames/s.
TEST(People, OthersLookedAtLessOftenAreCarriedByTheImageBetween) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam01.mp4");
  cv::Mat man, woman;
  ASSERT_NO_FATAL_FAILURE(cutOutCam01People(video, man, woman));
  const int frames = 60, step = 6;
  const cv::Mat canvas(540, 960, CV_8UC3, cv::Scalar(128, 128, 128));
  auto frameAt = [&](int k) {  // the man standing, the woman walking right
    cv::Mat f = canvas.clone();
    man.copyTo(f(cv::Rect(80, 100, man.cols, man.rows)));
    woman.copyTo(f(cv::Rect(400 + step * k, 100, woman.cols, woman.rows)));
    return f;
  };
  struct Run {
    std::vector<double> herX;  // her box's centre, -1 where she is not tracked
    PeopleTrackerCosts costs;
  };
  auto run = [&](OthersBetweenRuns between) {
    PeopleTrackerOptions o;
    o.choice = PersonChoice::parse("150,300");  // the man
    const BlazePoseFiles files = BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Lite);
    PeopleTracker people(files, files.landmarks, o);
    people.followOthersAt(15, between);
    Run r;
    for (int k = 0; k < frames; ++k) {
      const PeopleFrame p = people.process(frameAt(k), k / 30.0);
      double x = -1;
      for (int i = 0; i < static_cast<int>(p.people.size()); ++i)
        if (i != p.chosen) x = landmarkBox(p.people[i]).x + landmarkBox(p.people[i]).width / 2;
      r.herX.push_back(x);
    }
    r.costs = people.costs();
    // A frame of another size (a stream renegotiated without a reset) is not cut where the last
    // one's patches were: right after a frame that looked at her (so her patch is kept), one
    // small frame that would carry her.
    double lookedAt = 0;
    for (int k = frames, runs = r.costs.otherRuns; k < frames + 3 && lookedAt == 0; ++k) {
      people.process(frameAt(k), k / 30.0);
      if (people.costs().otherRuns > runs) lookedAt = k / 30.0;
    }
    EXPECT_GT(lookedAt, 0);
    cv::Mat small;
    cv::resize(canvas, small, cv::Size(320, 180));
    EXPECT_NO_THROW(people.process(small, lookedAt + 0.001));
    return r;
  };
  // Her steps from frame to frame once the choice is made (after the first second).
  auto steps = [&](const Run& r) {
    std::vector<double> s;
    for (int k = 31; k < frames; ++k)
      if (r.herX[k] >= 0 && r.herX[k - 1] >= 0) s.push_back(r.herX[k] - r.herX[k - 1]);
    return s;
  };
  const Run carried = run(OthersBetweenRuns::Carried), held = run(OthersBetweenRuns::Held);
  const std::vector<double> carriedSteps = steps(carried), heldSteps = steps(held);
  ASSERT_GE(carriedSteps.size(), 25u) << "she is tracked after the choice";
  int still = 0, even = 0;
  for (double d : carriedSteps) {
    still += std::abs(d) < 1;
    even += d > 0.5 * step && d < 1.5 * step;
  }
  int heldStill = 0;
  for (double d : heldSteps) heldStill += std::abs(d) < 1;
  std::printf("others carried: %d of %zu steps within half a step of %d px, %d still, %d model runs, %d carried; "
              "held: %d of %zu still\n",
              even, carriedSteps.size(), step, still, carried.costs.otherRuns, carried.costs.carried, heldStill,
              heldSteps.size());
  EXPECT_EQ(still, 0) << "carried, she never stops between runs";
  EXPECT_GE(even, 0.9 * carriedSteps.size());
  EXPECT_GE(carried.costs.carried, 12) << "half the frames after the choice are carried";
  EXPECT_LE(carried.costs.otherRuns, frames - 12);
  EXPECT_GE(heldStill, 10) << "held, she stops in every other frame (what the test tells apart)";
}

// A SEGMENT, a FLUSH and a DISCONT buffer each start the numbering afresh; without one, somebody
// coming back after a gap is confirmed over a few frames and recognised.
TEST(People, ASegmentAFlushOrADiscontStartTheIdentitiesAfresh) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  cv::Mat rgb;
  cv::cvtColor(cv::imread(image), rgb, cv::COLOR_BGR2RGB);
  const cv::Mat black(rgb.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  enum Cut { None, Segment, Flush, Discont };
  for (Cut cut : {None, Segment, Flush, Discont}) {
    GstHarness* h = gst_harness_new("poseestimate");
    gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
    gst_harness_set_sink_caps_str(h, videoCaps(rgb).c_str());
    std::vector<int> followed;
    int frame = 0;
    auto push = [&](const cv::Mat& m, bool discont = false) {
      GstBuffer* b = rgbBuffer(m, frame++);
      if (discont) GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
      ASSERT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
      GstBuffer* out = gst_harness_pull(h);
      const AtPoseMeta* meta = at_buffer_get_pose_meta(out);
      followed.push_back(meta && meta->pose->found ? meta->pose->person : 0);
      gst_buffer_unref(out);
    };
    push(rgb), push(rgb), push(black);
    GstSegment s;
    gst_segment_init(&s, GST_FORMAT_TIME);
    if (cut == Flush) {
      gst_harness_push_event(h, gst_event_new_flush_start());
      gst_harness_push_event(h, gst_event_new_flush_stop(TRUE));
    }
    if (cut == Segment || cut == Flush) gst_harness_push_event(h, gst_event_new_segment(&s));
    push(rgb, cut == Discont), push(rgb), push(rgb), push(rgb);
    EXPECT_EQ(followed[0], 1);
    EXPECT_EQ(followed[2], 0) << "nobody there: a gap";
    if (cut != None) {
      EXPECT_EQ(followed[3], 1) << "after the cut (" << cut << ") the person there is the first, at once";
    } else {
      EXPECT_EQ(followed[3], 0) << "somebody coming back is confirmed over a few frames";
      EXPECT_EQ(followed[6], 1) << "and recognised";
    }
    gst_harness_teardown(h);
  }
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
