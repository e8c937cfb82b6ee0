// Skeleton retargeting, the paper's "Action Transfer" section: each source frame is split into
// bone lengths and directions (eq. 4-5) and rebuilt from the root with the target's bone lengths
// (eq. 6). The midpoint of the feet is the fixed point: it follows the source's trajectory scaled
// by the leg-length ratio, so strides fit the new body. Beyond the paper: planted feet are
// locked so they do not skate, and directions can be smoothed.
#pragma once

#include <functional>
#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "skeleton/bones.h"
#include "skeleton/foot_contact.h"
#include "skeleton/skeleton.h"

namespace at {

enum class RetargetRoot { LeftFoot, Pelvis };

// Where the motion goes over the floor.
enum class TrajectoryMode {
  Keep,     // the source's own path and heading (from startPoint when given): calibrated scenes
  Fit,      // turned to startYaw, standing on floorHeight, and kept where floorSlack says the
            // camera sees the whole body: steps that would leave are shortened near the edge
  InPlace,  // turned and grounded as Fit, the pelvis kept over the start point (no travel)
};

// What follows the source's trajectory (scaled by the leg-length ratio).
enum class FixedPoint {
  Feet,    // the feet's midpoint (the paper's): for motion capture, whose feet are exact
  Pelvis,  // the pelvis (else the hips' midpoint), kept on the ground by the feet's midpoint slowly
           // (groundSeconds): for a video source, whose pelvis is steadier than its feet (the
           // swinging foot's landmarks shake)
};

struct RetargetOptions {
  RetargetRoot root = RetargetRoot::LeftFoot;
  FixedPoint fixedPoint = FixedPoint::Feet;
  double groundSeconds = 0.5;  // fixedPoint Pelvis: the time constant of the feet's height
  // Where the feet midpoint starts (x, z on the floor); none: where the source's started.
  std::optional<Eigen::Vector2d> startPoint;
  TrajectoryMode trajectory = TrajectoryMode::Keep;
  // Fit and in-place: the target's floor (y) and its ankles' height above it; at the first frame
  // the lower ankle stands there (a source's own floor is not known: a video's is hips-centred).
  std::optional<double> floorHeight;
  double ankleHeight = 0.08;
  // Fit and in-place: the direction the target faced (radians about +Y, 0 = +Z, pi/2 = +X); the
  // motion is turned about its start so that its first frame faces it.
  std::optional<double> startYaw;
  // Fit: how much room the body has in view (> 0: wholly inside) with its feet midpoint at a
  // floor point (x, z) and its joints in `body` (x, z relative to that point, y above the floor).
  std::function<double(const Eigen::Vector2d&, const Eigen::AlignedBox3d&)> floorSlack;
  // Fit: how fast (m/s) the path is pulled back towards more room when the body has less than
  // the confinement's margin (a jump near the top of the picture, a start close to its edge).
  double recentreSpeed = 0.4;
  // s: Fit: the pull waits while a foot is planted, and eases in and out over this time constant.
  double recentreEase = 0.2;
  // s: Fit: the body's box that floorSlack sees, smoothed with this time constant.
  double reachSeconds = 0.3;
  bool footLock = true;
  FootContactOptions contact;
  // 0 = off; up to 0.95: weight of the previous frame's bone direction (exponential smoothing).
  double smoothing = 0.0;
  // Where a joint has several children (the pelvis: hips and spine; the chest: neck and
  // collars), keep the target's angles between them and take only the group's orientation from
  // the source, so the result is a pose of the target's own skeleton (what a body model can
  // reach). Needs a target skeleton, not only lengths.
  bool targetBranches = false;
};

class Retargeter {
 public:
  // `target` gives the bones to use; its unknown bones take the source's length scaled by the
  // leg-length ratio.
  Retargeter(const BoneLengths& target, RetargetOptions options = {});
  // The target as a skeleton (its rest pose): lengths, and directions for targetBranches.
  Retargeter(const Skeleton& target, RetargetOptions options = {});

  // Directions of the target's rest skeleton, for targetBranches (the lengths stay as given).
  void setTargetDirections(const Skeleton& target);

  // Retargets the next frame of a stream (dt: seconds since the previous frame). `planted`: the
  // source's own contacts where it knows them (a video source decides them from the image and
  // the world), held instead of those detected on the retargeted ankles.
  Skeleton process(const Skeleton& source, double dt, const FootContacts* planted = nullptr);
  // Forgets all temporal state (trajectory origin, contacts, locks, smoothing).
  void reset();

  // Contacts detected on the last processed frame (before the lock).
  const FootContacts& contacts() const { return contacts_; }
  double legRatio() const { return ratio_; }
  // The turn applied to the motion (radians about +Y; 0 until the first frame, or in Keep mode).
  double turn() const { return turn_; }

 private:
  std::optional<double> facingYaw(const Skeleton& s) const;
  BoneLengths target_;
  BoneDirections targetDirections_;
  RetargetOptions options_;
  const JointLayout* layout_;
  int rootJoint_;
  int leftAnkle_, rightAnkle_, pelvis_, leftHip_ = -1, rightHip_ = -1;
  FootContactDetector detector_;
  FootLock lock_;
  FootContacts contacts_;
  // Temporal state.
  bool started_ = false;
  Eigen::Vector3d sourceStartMid_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d sourceStartFeet_ = Eigen::Vector3d::Zero();
  double startFeetHeight_ = 0.0, groundOffset_ = 0.0;  // fixedPoint Pelvis: the feet's height, followed slowly
  double sourceLegSum_ = 0.0;
  int sourceLegCount_ = 0;
  double ratio_ = 1.0;
  double turn_ = 0.0;
  double recentrePull_ = 1.0;  // 0..1: how much of recentreSpeed pulls now (0 while a foot is planted)
  double startHeight_ = 0.0;               // Fit/in-place: the feet midpoint's height at the start
  Eigen::Vector2d lastRaw_ = Eigen::Vector2d::Zero(), confined_ = Eigen::Vector2d::Zero();
  Eigen::AlignedBox3d reach_;  // the body's box as the view's confinement sees it
  Eigen::Vector2d pelvisOffset_ = Eigen::Vector2d::Zero();  // in-place: pelvis - feet midpoint at the start
  std::vector<Eigen::Vector3d> lastDirections_;
  std::vector<bool> haveLastDirection_;
};

}  // namespace at
