// Keyframes of a target video: of a person turning in front of a camera, the few frames
// that add views of the body — a body yaw or a limb pose the kept frames do not have — and are
// sharp. The choice streams: frames are offered one at a time and at most `capacity` are kept, so
// time and memory do not grow with the video's length.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "perception/blazepose.h"

namespace at {

// How a frame shows the body, from BlazePose's world landmarks (camera-aligned, hips-centred).
struct ViewDescriptor {
  double yawDegrees = 0;   // the body's facing seen from the camera: 0 facing it, +-180 its back
  // Upper arms and thighs (left arm, right arm, left leg, right leg): their angle from the
  // torso's down direction, degrees (0 hanging, 90 held out level).
  std::array<double, 4> limbDegrees{};
  double sharpness = 1;    // 0..1, see frameSharpness
};
ViewDescriptor describeView(const PoseLandmarks& l, double sharpness);
// How different two views are, in degrees: the yaw difference (around the circle) and a quarter
// of the largest limb difference.
double viewDistance(const ViewDescriptor& a, const ViewDescriptor& b);

// A no-reference blur measure of `rgb` inside `box`, 0 (blurred) .. 1 (sharp): one less Crete-Roffet,
// Dolmiere, Ladret and Nicolas's blur effect (SPIE 2007), the share of the neighbour-to-neighbour
// variation that a further 9-pixel blur takes away, in the blurrier of the two directions (motion
// blurs along one). It depends little on how much texture the clothes have or on brightness. The
// box is worked on at most 512 px high.
double frameSharpness(const cv::Mat& rgb, const cv::Rect& box);
// Below this a frame is called blurred in the messages.
constexpr double kBlurredSharpness = 0.45;

// The person's box in the frame from the landmarks (head to feet, with a margin); whether the
// frame's edge cuts the person off: a landmark lies outside the frame or within 1% of its edge
// (BlazePose places the landmarks the frame does not hold too).
cv::Rect personBox(const PoseLandmarks& l, int width, int height);
bool cutOffByFrameEdge(const PoseLandmarks& l, int width, int height);

// The kept set: up to `capacity` views. While there is room every view is kept. The yaw circle is
// cut into `capacity` equal sides; once full, a view of a side no kept view shows takes the slot
// of one from the side with the most, and otherwise competes with the views of its own side: of
// those the one that adds least goes (nearest to another by viewDistance, weighed by sharpness).
// So a turn gives a view of every side, the sharpest of alike frames; a video that stays on one
// side spreads its views over its limb poses. (A choice by pairwise distance alone drifts on a
// turn: the frames last seen crowd together and the first side is thinned away.)
class KeyframeSelector {
 public:
  explicit KeyframeSelector(int capacity);
  // The slot the new view is to be stored in (a new slot, or one whose view it replaces), or -1
  // when it is dropped.
  int offer(const ViewDescriptor& d);
  const std::vector<ViewDescriptor>& kept() const { return kept_; }
  int capacity() const { return capacity_; }

 private:
  int yawBin(const ViewDescriptor& d) const;
  int capacity_;
  std::vector<ViewDescriptor> kept_;
};

// Frames (given as kept-set indices) ordered so that each adds the most: the sharpest, most
// frontal view first, then each time the view farthest from those already taken. Coverage with
// 1, 3 and all views is reported in this order.
std::vector<int> viewOrder(const std::vector<ViewDescriptor>& views);

// Lists of frame numbers as people read them: "3, 7-12, 40".
std::string frameRanges(const std::vector<int>& frames);

}  // namespace at
