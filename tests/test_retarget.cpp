#include <gtest/gtest.h>

#include <cmath>

#include "motion/motion_stream.h"
#include "skeleton/bones.h"
#include "skeleton/foot_contact.h"
#include "skeleton/retarget.h"
#include "skeleton/trajectory.h"
#include "common/camera.h"
#include "test_data.h"

using namespace at;

namespace {
SkeletonSequence walk(const char* layout = "smpl-24") {
  MotionReadOptions o;
  o.layout = &jointLayout(layout);
  return readMotionFile(dataDir() + "/mocap/cmu/131_01.bvh", o);
}

// A target body with longer legs and shorter arms than the source.
BoneLengths oddTarget(const Skeleton& source) {
  BoneLengths t = measureBoneLengths(source);
  const JointLayout& l = *source.layout;
  for (int j = 0; j < l.size(); ++j) {
    const std::string& n = l.joints[j];
    const bool leg = n.find("knee") != std::string::npos || n.find("ankle") != std::string::npos ||
                     n.find("Knee") != std::string::npos || n.find("Foot") != std::string::npos;
    const bool arm = n.find("elbow") != std::string::npos || n.find("wrist") != std::string::npos ||
                     n.find("Elbow") != std::string::npos || n.find("Wrist") != std::string::npos;
    t.length[j] *= leg ? 1.3 : arm ? 0.8 : 1.1;
  }
  return t;
}

Eigen::Vector3d feetMid(const Skeleton& s) {
  return 0.5 * (s.position[s.layout->indexOf(Landmark::LAnkle)] + s.position[s.layout->indexOf(Landmark::RAnkle)]);
}
}  // namespace

TEST(Retarget, BoneLengthsAreTheTargetsAndDirectionsTheSources) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  for (const char* layout : {"smpl-24", "h36m-17", "coco-17", "blazepose-33"}) {
    SCOPED_TRACE(layout);
    const SkeletonSequence seq = walk(layout);
    const BoneLengths target = oddTarget(seq.frames[0]);
    for (bool lock : {false, true}) {
      RetargetOptions o;
      o.footLock = lock;
      Retargeter r(target, o);
      for (const Skeleton& src : seq.frames) {
        const Skeleton out = r.process(src, 1.0 / seq.fps);
        const BoneLengths got = measureBoneLengths(out);
        const BoneDirections dSrc = measureBoneDirections(src), dOut = measureBoneDirections(out);
        for (int j = 0; j < out.size(); ++j) {
          if (out.layout->parents[j] < 0 || !target.known[j]) continue;
          ASSERT_NEAR(got.length[j], target.length[j], 1e-5) << out.layout->joints[j];
          if (!lock && dSrc.known[j]) ASSERT_LT((dOut.direction[j] - dSrc.direction[j]).norm(), 1e-6) << out.layout->joints[j];
        }
      }
    }
  }
}

TEST(Retarget, FeetMidpointFollowsTheScaledSourceTrajectory) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  const SkeletonSequence seq = walk();
  const BoneLengths target = oddTarget(seq.frames[0]);
  const double ratio = target.legLength() / measureBoneLengths(seq.frames[0]).legLength();
  RetargetOptions o;
  o.footLock = false;
  Retargeter r(target, o);
  const Eigen::Vector3d src0 = feetMid(seq.frames[0]);
  double travelled = 0;
  for (const Skeleton& src : seq.frames) {
    const Skeleton out = r.process(src, 1.0 / seq.fps);
    // The midpoint starts where the source's did and moves ratio times as far.
    const Eigen::Vector3d want = Eigen::Vector3d(src0.x(), ratio * src0.y(), src0.z()) + r.legRatio() * (feetMid(src) - src0);
    ASSERT_LT((feetMid(out) - want).norm(), 1e-9);
    travelled = (feetMid(src) - src0).norm();
  }
  EXPECT_NEAR(r.legRatio(), ratio, 0.02);
  EXPECT_GT(travelled, 2.0);  // the walk goes somewhere

  // start-position puts the start on a chosen point of the floor.
  o.startPoint = Eigen::Vector2d(1.5, -2.0);
  Retargeter placed(target, o);
  const Skeleton first = placed.process(seq.frames[0], 1.0 / seq.fps);
  EXPECT_NEAR(feetMid(first).x(), 1.5, 1e-9);
  EXPECT_NEAR(feetMid(first).z(), -2.0, 1e-9);
}

// A video source's swinging foot shakes: with the pelvis as the fixed point that shake stays in
// the foot instead of moving the whole body.
TEST(Retarget, ThePelvisAsFixedPointKeepsAShakingFootOutOfTheBody) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  const SkeletonSequence seq = walk();
  const BoneLengths target = oddTarget(seq.frames[0]);
  const int pelvis = seq.frames[0].layout->indexOf(Landmark::Pelvis);
  const int rightAnkle = seq.frames[0].layout->indexOf(Landmark::RAnkle);
  auto pelvisAcceleration = [&](FixedPoint fixedPoint, double* followed) {
    RetargetOptions o;
    o.fixedPoint = fixedPoint;
    o.footLock = false;
    Retargeter r(target, o);
    std::vector<Eigen::Vector3d> path;
    const Eigen::Vector3d src0 = seq.frames[0].position[pelvis];
    *followed = 0;
    for (std::size_t i = 0; i < 240; ++i) {
      Skeleton src = seq.frames[i];
      src.position[rightAnkle].x() += (i % 2 ? 0.03 : -0.03);  // 3 cm of shake, frame to frame
      const Skeleton out = r.process(src, 1.0 / seq.fps);
      path.push_back(out.position[pelvis]);
      // Over the floor, the pelvis follows the source's, scaled.
      Eigen::Vector3d d = out.position[pelvis] - (src0 + r.legRatio() * (src.position[pelvis] - src0));
      d.y() = 0;
      *followed = std::max(*followed, d.norm());
    }
    double sum = 0;
    for (std::size_t i = 1; i + 1 < path.size(); ++i) sum += (path[i + 1] - 2 * path[i] + path[i - 1]).norm();
    return sum / (path.size() - 2);
  };
  double followedFeet = 0, followedPelvis = 0;
  const double feet = pelvisAcceleration(FixedPoint::Feet, &followedFeet);
  const double byPelvis = pelvisAcceleration(FixedPoint::Pelvis, &followedPelvis);
  EXPECT_LT(followedPelvis, 0.02) << "the pelvis follows the source's over the floor, scaled";
  EXPECT_LT(byPelvis, 0.25 * feet) << byPelvis << " vs " << feet;
}

TEST(Retarget, ResetStartsTheTrajectoryAgain) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  const SkeletonSequence seq = walk();
  RetargetOptions o;
  o.startPoint = Eigen::Vector2d(0, 0);
  Retargeter r(measureBoneLengths(seq.frames[0]), o);
  for (int k = 0; k < 800; ++k) r.process(seq.frames[k], 1.0 / 120);
  const Skeleton before = r.process(seq.frames[800], 1.0 / 120);
  EXPECT_GT(std::hypot(feetMid(before).x(), feetMid(before).z()), 0.5);
  r.reset();
  const Skeleton after = r.process(seq.frames[800], 1.0 / 120);
  EXPECT_LT(std::hypot(feetMid(after).x(), feetMid(after).z()), 1e-9);
}

// A planted foot whose source slides slowly: the lock holds it still, and lets it go when lifted.
// A person standing, h36m-17, metres, Y up.
Skeleton standingH36m() {
  Skeleton base(jointLayout("h36m-17"));
  const double pos[17][3] = {{0, 0.95, 0},   {-0.1, 0.9, 0}, {-0.1, 0.5, 0.02}, {-0.1, 0.08, 0}, {0.1, 0.9, 0},
                             {0.1, 0.5, 0.02}, {0.1, 0.08, 0}, {0, 1.2, 0},      {0, 1.45, 0},    {0, 1.55, 0.05},
                             {0, 1.7, 0},    {0.2, 1.45, 0}, {0.3, 1.2, 0},     {0.35, 0.95, 0}, {-0.2, 1.45, 0},
                             {-0.3, 1.2, 0}, {-0.35, 0.95, 0}};
  for (int j = 0; j < 17; ++j) {
    base.position[j] = Eigen::Vector3d(pos[j][0], pos[j][1], pos[j][2]);
    base.confidence[j] = 1.0;
  }
  return base;
}

TEST(Retarget, TheSourcesOwnContactsAreHeldInsteadOfTheDetectedOnes) {
  // A video's left ankle shakes 2 cm to each side frame by frame (0.6 m/s at 30 frames/s: too fast
  // for contacts detected on the ankles), but the source, which saw the foot planted in the image,
  // says it is planted until frame 40.
  const JointLayout& l = jointLayout("h36m-17");
  const Skeleton base = standingH36m();
  const int lAnkle = l.indexOf("LFoot");
  Retargeter detected(measureBoneLengths(base)), told(measureBoneLengths(base));
  std::vector<Eigen::Vector3d> free, held;
  for (int f = 0; f < 60; ++f) {
    Skeleton s = base;
    s.position[lAnkle].x() += f % 2 ? 0.02 : -0.02;
    FootContacts planted;
    planted.planted = {f < 40, false};
    free.push_back(detected.process(s, 1.0 / 30).position[lAnkle]);
    held.push_back(told.process(s, 1.0 / 30, &planted).position[lAnkle]);
    EXPECT_EQ(told.contacts().planted[0], f < 40) << f;
  }
  EXPECT_FALSE(detected.contacts().planted[0]);
  double shakeFree = 0, shakeHeld = 0;
  for (int f = 6; f < 36; ++f) {
    shakeFree = std::max(shakeFree, (free[f] - free[f - 1]).norm());
    shakeHeld = std::max(shakeHeld, (held[f] - held[f - 1]).norm());
  }
  EXPECT_GT(shakeFree, 0.02) << "the detector held a shaking foot";
  EXPECT_LT(shakeHeld, 0.001) << "the foot the source said planted moved";
  EXPECT_LT((held[55] - free[55]).norm(), 1e-6) << "after the source's contact the ankle follows the source again";
}

TEST(Retarget, PlantedFootStaysStillUnderTheLock) {
  const JointLayout& l = jointLayout("h36m-17");
  const Skeleton base = standingH36m();
  const BoneLengths target = measureBoneLengths(base);
  const int lAnkle = l.indexOf("LFoot"), lKnee = l.indexOf("LKnee"), lHip = l.indexOf("LHip");
  auto frame = [&](int f) {
    // The whole body drifts forward 1 mm per frame (slow: a planted foot that skates), and from
    // frame 60 the left shin swings back 6 degrees a frame, up to 60 (the foot lifts).
    Skeleton s = base;
    if (f > 60) {
      const double a = std::min(60.0, 6.0 * (f - 60)) * M_PI / 180;
      const Eigen::Vector3d knee = s.position[lKnee];
      const double shin = (s.position[lAnkle] - knee).norm();
      s.position[lAnkle] = knee + shin * Eigen::Vector3d(0, -std::cos(a), -std::sin(a));
    }
    for (auto& p : s.position) p.z() += 0.001 * f;
    return s;
  };
  auto run = [&](bool lock, std::vector<Eigen::Vector3d>& ankles, std::vector<bool>& planted) {
    RetargetOptions o;
    o.footLock = lock;
    Retargeter r(target, o);
    for (int f = 0; f < 90; ++f) {
      const Skeleton out = r.process(frame(f), 1.0 / 30);
      ankles.push_back(out.position[lAnkle]);
      planted.push_back(r.contacts().planted[0]);
      EXPECT_NEAR((out.position[lKnee] - out.position[lHip]).norm(), target.length[lKnee], 1e-9);
      EXPECT_NEAR((out.position[lAnkle] - out.position[lKnee]).norm(), target.length[lAnkle], 1e-9);
    }
  };
  std::vector<Eigen::Vector3d> locked, free;
  std::vector<bool> plantedLocked, plantedFree;
  run(true, locked, plantedLocked);
  run(false, free, plantedFree);
  EXPECT_TRUE(plantedLocked[30]);
  EXPECT_FALSE(plantedLocked[70]);
  // Frames 10..55: planted. Without the lock the ankle skates 45 mm, with it it stays within 1 mm.
  EXPECT_NEAR((free[55] - free[10]).norm(), 0.045, 1e-6);
  EXPECT_LT((locked[55] - locked[10]).norm(), 1e-3);
  // After the lift the lock lets go within a few frames: the ankle follows the source again.
  EXPECT_LT((locked[80] - free[80]).norm(), 1e-6);
  // and it does not jump while letting go.
  for (int f = 56; f < 70; ++f) EXPECT_LT((locked[f + 1] - locked[f]).norm(), 0.08) << f;
}

TEST(FootLock, LetsAFootGoOverTheSameTimeAtAnyFrameRate) {
  // The left ankle held while the body moves 8 cm forward, then let go: the foot goes from where
  // it was held to where the body has it over 0.2 s, at 30 and at 60 frames/s alike (faded over
  // a count of frames it went twice as fast at 60).
  const JointLayout& l = jointLayout("h36m-17");
  const int ankle = l.indexOf("LFoot");
  const auto letGo = [&](double fps, double* speed) {
    FootLock lock(l);
    const double dt = 1.0 / fps;
    double freed = -1;
    *speed = 0;
    Eigen::Vector3d last = Eigen::Vector3d::Zero();
    for (int f = 0; f * dt < 1.0; ++f) {
      const double t = f * dt;
      Skeleton s = standingH36m();
      for (auto& p : s.position) p.z() += 0.08 * std::min(t, 0.4) / 0.4;
      const Eigen::Vector3d unheld = s.position[ankle];
      lock.apply(s, FootContacts{{t < 0.5, false}}, f == 0 ? 0.0 : dt);
      if (t > 0.5) *speed = std::max(*speed, (s.position[ankle] - last).norm() / dt);
      if (t >= 0.5 && freed < 0 && (s.position[ankle] - unheld).norm() < 1e-6) freed = t - 0.5;
      last = s.position[ankle];
    }
    return freed;
  };
  double speed30 = 0, speed60 = 0;
  const double at30 = letGo(30, &speed30), at60 = letGo(60, &speed60);
  EXPECT_NEAR(at30, 0.2, 1.0 / 30 + 1e-9);
  EXPECT_NEAR(at60, 0.2, 1.0 / 60 + 1e-9);
  // 8 cm in 0.2 s: 0.4 m/s.
  EXPECT_NEAR(speed30, 0.4, 0.05);
  EXPECT_NEAR(speed60, 0.4, 0.05);
}

TEST(Retarget, FootSkateOnTheCmuWalkIsSmallerWithTheLock) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  const SkeletonSequence seq = walk();
  const BoneLengths target = oddTarget(seq.frames[0]);
  auto skate = [&](bool lock) {
    RetargetOptions o;
    o.footLock = lock;
    Retargeter r(target, o);
    double drift = 0;
    int planted = 0;
    std::array<Eigen::Vector3d, 2> prev;
    std::array<bool, 2> was = {false, false};
    for (const Skeleton& src : seq.frames) {
      const Skeleton out = r.process(src, 1.0 / seq.fps);
      for (int side = 0; side < 2; ++side) {
        const Eigen::Vector3d a = out.position[out.layout->indexOf(side ? Landmark::RAnkle : Landmark::LAnkle)];
        if (r.contacts().planted[side] && was[side]) {
          drift += std::hypot(a.x() - prev[side].x(), a.z() - prev[side].z());
          ++planted;
        }
        was[side] = r.contacts().planted[side];
        prev[side] = a;
      }
    }
    EXPECT_GT(planted, 300);  // a walk has its feet on the ground most of the time
    return drift;
  };
  const double with = skate(true), without = skate(false);
  EXPECT_LT(with, 0.5 * without) << "with " << with << " m, without " << without << " m";
}

TEST(Retarget, ExplicitBoneLengthsParse) {
  const JointLayout& l = jointLayout("smpl-24");
  const BoneLengths b = parseBoneLengths("left_knee=0.42, right_knee=0.43", l);
  EXPECT_TRUE(b.known[l.indexOf("left_knee")]);
  EXPECT_DOUBLE_EQ(b.length[l.indexOf("right_knee")], 0.43);
  EXPECT_FALSE(b.known[l.indexOf("left_ankle")]);
  EXPECT_THROW(parseBoneLengths("left_kneee=0.4", l), std::invalid_argument);
  EXPECT_THROW(parseBoneLengths("left_knee=-1", l), std::invalid_argument);
  EXPECT_THROW(parseBoneLengths("pelvis=0.1", l), std::invalid_argument);
  EXPECT_THROW(parseBoneLengths("left_knee", l), std::invalid_argument);
}

TEST(Retarget, FramesWithoutFeetBecomeNoPerson) {
  const JointLayout& l = jointLayout("smpl-24");
  Skeleton s(l);
  for (int j = 0; j < l.size(); ++j) {
    s.position[j] = Eigen::Vector3d(0, 0.04 * j, 0);
    s.confidence[j] = 1;
  }
  Retargeter r(measureBoneLengths(s));
  s.confidence[l.indexOf("left_ankle")] = 0;
  EXPECT_TRUE(r.process(s, 1.0 / 30).empty());
}

TEST(Retarget, SmoothingLowersJitterAndKeepsBones) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  SkeletonSequence seq = walk();
  // 1 cm of noise on every joint, as a video estimate would have.
  std::srand(7);
  for (auto& s : seq.frames)
    for (auto& p : s.position)
      for (int c = 0; c < 3; ++c) p[c] += 0.01 * (2.0 * std::rand() / RAND_MAX - 1.0);
  const BoneLengths target = measureBoneLengths(walk().frames[0]);
  auto jitter = [&](double smoothing) {
    RetargetOptions o;
    o.smoothing = smoothing;
    o.footLock = false;
    Retargeter r(target, o);
    std::vector<Skeleton> out;
    for (const auto& s : seq.frames) out.push_back(r.process(s, 1.0 / seq.fps));
    double acc = 0;
    const int wrist = out[0].layout->indexOf("left_wrist");
    for (std::size_t k = 1; k + 1 < out.size(); ++k)
      acc += (out[k + 1].position[wrist] - 2 * out[k].position[wrist] + out[k - 1].position[wrist]).norm();
    const BoneLengths b = measureBoneLengths(out[500]);
    EXPECT_NEAR(b.length[wrist], target.length[wrist], 1e-9);
    return acc / (out.size() - 2);
  };
  const double off = jitter(0.0), on = jitter(0.7);
  EXPECT_LT(on, 0.5 * off) << "smoothing on " << on << ", off " << off;
}

// A path confined to a disc of radius 1 (slack: the distance to its edge).
// A walk that would leave the view is held inside it. What the view holds is the body's box as it
// reaches out over a moment (0.3 s), not frame by frame: each frame's swinging limbs moved the
// room left, and the path with it, a jolt a frame.
TEST(Retarget, TheViewHoldsAWalkByItsSteadyReachNotEachFramesLimbs) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  const SkeletonSequence seq = walk();
  const BoneLengths target = oddTarget(seq.frames[0]);
  const int pelvis = seq.frames[0].layout->indexOf(Landmark::Pelvis);
  // A floor square 3 m wide about the start, which the body's box must stay on.
  const auto room = [](const Eigen::Vector2d& p, const Eigen::AlignedBox3d& body) {
    return 1.5 - std::max({std::abs(p.x() + body.min().x()), std::abs(p.x() + body.max().x()), std::abs(p.y() + body.min().z()),
                           std::abs(p.y() + body.max().z())});
  };
  struct Figures {
    double accelerationP95 = 0, leastRoom = 1e9;
  };
  const auto run = [&](double reachSeconds) {
    RetargetOptions o;
    o.trajectory = TrajectoryMode::Fit;
    o.fixedPoint = FixedPoint::Pelvis;
    o.floorHeight = 0.0;
    o.startPoint = Eigen::Vector2d(0, 0);
    o.reachSeconds = reachSeconds;
    o.floorSlack = room;
    Retargeter r(target, o);
    std::vector<Eigen::Vector3d> path;
    Figures out;
    for (const Skeleton& src : seq.frames) {
      const Skeleton s = r.process(src, 1.0 / seq.fps);
      path.push_back(s.position[pelvis]);
      // The room left about the pelvis (a body 0.3 m about it).
      const Eigen::Vector3d& p = s.position[pelvis];
      out.leastRoom = std::min(out.leastRoom, 1.5 - 0.3 - std::max(std::abs(p.x()), std::abs(p.z())));
    }
    std::vector<double> a;
    for (std::size_t i = 1; i + 1 < path.size(); ++i) a.push_back((path[i + 1] - 2 * path[i] + path[i - 1]).norm());
    std::sort(a.begin(), a.end());
    out.accelerationP95 = a[a.size() * 95 / 100];
    return out;
  };
  const Figures eachFrame = run(0.0), steady = run(0.3);
  std::printf("pelvis acceleration p95 %.2f -> %.2f mm/frame^2; least room %.3f -> %.3f m\n", 1e3 * eachFrame.accelerationP95,
              1e3 * steady.accelerationP95, eachFrame.leastRoom, steady.leastRoom);
  EXPECT_LT(steady.accelerationP95, 0.7 * eachFrame.accelerationP95);
  EXPECT_GT(eachFrame.leastRoom, 0.0) << "held in";
  EXPECT_GT(steady.leastRoom, eachFrame.leastRoom - 0.05) << "held in as well, within a few centimetres";
}

// A person who stands where the view has too little room for him (a narrow photo, arms out) is
// not pulled into it while a foot is planted: that pull slides the planted foot over the
// picture's floor. Once neither foot is planted, the pull brings him in.
TEST(Retarget, TheViewDoesNotDragABodyThatStands) {
  const Skeleton base = standingH36m();
  const int lAnkle = base.layout->indexOf("LFoot");
  // Floor room: 1 m about the origin, minus the body's reach; he starts 0.95 m out.
  const auto room = [](const Eigen::Vector2d& p, const Eigen::AlignedBox3d& body) {
    return 1.0 - std::max(std::abs(p.x() + body.min().x()), std::abs(p.x() + body.max().x()));
  };
  const auto run = [&](bool standing) {
    RetargetOptions o;
    o.trajectory = TrajectoryMode::Fit;
    o.floorHeight = 0.0;
    o.startPoint = Eigen::Vector2d(0.95, 0);
    o.floorSlack = room;
    Retargeter r(measureBoneLengths(base), o);
    FootContacts contacts;
    contacts.planted = {standing, standing};
    std::vector<Eigen::Vector3d> ankle;
    for (int f = 0; f < 60; ++f) ankle.push_back(r.process(base, 1.0 / 30, &contacts).position[lAnkle]);
    return ankle;
  };
  const std::vector<Eigen::Vector3d> stands = run(true), floats = run(false);
  double slide = 0;
  for (std::size_t f = 1; f < stands.size(); ++f) slide = std::max(slide, (stands[f] - stands[f - 1]).norm());
  EXPECT_LT(slide, 1e-3) << "the planted feet slid while the body was pulled into view";
  EXPECT_LT(floats.back().x(), floats.front().x() - 0.2) << "a body without a planted foot is pulled into view";
}

TEST(Trajectory, AWalkOutOfTheAreaSlowsAtItsEdgeAndCanTurnBack) {
  const at::FloorSlack disc = [](const Eigen::Vector2d& p) { return 1.0 - p.norm(); };
  Eigen::Vector2d p(0, 0);
  for (int i = 0; i < 200; ++i) p = at::confineStep(disc, p, Eigen::Vector2d(0.05, 0));  // 10 m straight out
  EXPECT_GT(p.x(), 0.9);   // it went most of the way
  EXPECT_LE(p.norm(), 1.0);  // and stayed inside
  const Eigen::Vector2d back = at::confineStep(disc, p, Eigen::Vector2d(-0.05, 0));
  EXPECT_NEAR(back.x(), p.x() - 0.05, 1e-9);  // turning back is never held up
  // Along the edge it goes on, as the retargeter steps it (confined, then pulled back in).
  Eigen::Vector2d along = p;
  for (int i = 0; i < 20; ++i) along = at::recentre(disc, at::confineStep(disc, along, Eigen::Vector2d(0, 0.05)), 0.02);
  EXPECT_GT(along.y(), 0.3);
  EXPECT_LE(along.norm(), 1.0 + 1e-9);
  // Short of room, recentre pulls inwards by at most what it is allowed.
  const Eigen::Vector2d pulled = at::recentre(disc, Eigen::Vector2d(0.99, 0), 0.01);
  EXPECT_NEAR(pulled.x(), 0.98, 1e-6);
  EXPECT_EQ(at::recentre(disc, Eigen::Vector2d(0.5, 0), 0.01), Eigen::Vector2d(0.5, 0));  // room enough: unchanged
}

// A camera 4 m in front of the origin at head height looking at it: a body there is in view,
// one far to the side or behind the camera is not, and one walking at the camera grows too big.
TEST(Trajectory, FloorViewSaysWhereTheWholeBodyIsSeen) {
  at::Camera c;
  c.width = 640, c.height = 480;
  c.K << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1;
  // At (0, 1, 4) looking along -Z, up +Y: camera x = world x, y = -world y, z = -world z.
  c.R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  c.t = -c.R * Eigen::Vector3d(0, 1.0, 4);
  ASSERT_GT(c.toCamera(Eigen::Vector3d::Zero()).z(), 3.9);
  const at::FloorView view(c, 1.7, Eigen::Vector2d(0, 0));
  EXPECT_GT(view.slack(Eigen::Vector2d(0, 0)), 0);
  EXPECT_LT(view.slack(Eigen::Vector2d(5, 0)), 0);   // beside the picture
  EXPECT_LT(view.slack(Eigen::Vector2d(0, 6)), 0);   // behind the camera
  EXPECT_LT(view.slack(Eigen::Vector2d(0, 2.5)), 0); // close: more than 1.3 times as tall
  EXPECT_GT(view.pixelHeight(Eigen::Vector2d(0, 1)), view.pixelHeight(Eigen::Vector2d(0, 0)));
  // A raised body (a jump) has less room than the same body standing.
  const Eigen::AlignedBox3d standing(Eigen::Vector3d(-0.3, 0, -0.3), Eigen::Vector3d(0.3, 1.7, 0.3));
  const Eigen::AlignedBox3d jumping(Eigen::Vector3d(-0.3, 1.5, -0.3), Eigen::Vector3d(0.3, 3.2, 0.3));
  EXPECT_GT(view.slack(Eigen::Vector2d(0, 0), standing), 0);
  EXPECT_LT(view.slack(Eigen::Vector2d(0, 0), jumping), 0);  // its head above the picture
}

// How retargeting moved a body as a whole: a known similarity is found again; a camera moved with
// it sees the moved joints on the same pixels.
TEST(Retarget, TheSimilarityBetweenFramesAndTheCameraMovedWithIt) {
  AT_DATA_FILE(f, "mocap/cmu/131_01.bvh");
  const Skeleton source = walk().frames.at(200);
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d shift(1.5, 0.0, -2.0);
  Skeleton moved = source;
  for (auto& p : moved.position) p = 1.2 * turn * p + shift;
  const std::optional<Similarity> s = similarityBetween(source, moved);
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->scale, 1.2, 1e-9);
  EXPECT_LT((s->rotation - turn).norm(), 1e-9);
  EXPECT_LT((s->translation - shift).norm(), 1e-9);

  Camera c;
  c.width = 1280, c.height = 720;
  c.K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  c.R = Eigen::Vector3d(1, -1, -1).asDiagonal();
  c.t = -c.R * (source.position[0] + Eigen::Vector3d(0.3, 0.2, 4.0));
  const Camera after = movedWithWorld(c, s->scale, s->rotation, s->translation);
  for (int j = 0; j < source.size(); ++j)
    EXPECT_LT((after.project(moved.position[j]) - c.project(source.position[j])).norm(), 1e-6) << j;

  // Too little to tell: fewer than 4 shared joints, or all in one point.
  Skeleton few = source;
  for (int j = 3; j < few.size(); ++j) few.confidence[j] = 0;
  EXPECT_FALSE(similarityBetween(few, moved));
  Skeleton point = source;
  for (auto& p : point.position) p = Eigen::Vector3d(1, 2, 3);
  EXPECT_FALSE(similarityBetween(point, moved));
}
