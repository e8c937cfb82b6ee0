// BlazePose results as our skeletons (blazepose-33 layout): image space in frame pixels, or
// world space in metres turned into our axes (+Y up, right-handed: BlazePose's y down and z
// away from the camera both flip), hips-centred. In image space a landmark less visible than
// `minVisibility` gets confidence 0; in world space it keeps its place (the model puts hidden
// joints where they must be) with a confidence of at least 0.05. A frame without a person is an
// empty skeleton.
#pragma once

#include <array>
#include <utility>

#include "perception/blazepose.h"
#include "skeleton/skeleton.h"

namespace at {

Skeleton skeletonFromPose(const PoseLandmarks& pose, SkeletonSpace space, double minVisibility = 0.5);
// A world skeleton at given positions (already in our world, e.g. MonocularTrajectory's), with
// the confidences world space gets.
Skeleton skeletonFromPose(const PoseLandmarks& pose, const std::array<Eigen::Vector3d, kBlazePoseLandmarks>& world,
                          double minVisibility = 0.5);

// The bones people expect to see drawn between BlazePose landmarks (MediaPipe's connections).
extern const std::array<std::pair<int, int>, 35> kBlazePoseConnections;

}  // namespace at
