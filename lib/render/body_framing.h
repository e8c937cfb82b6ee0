// Cameras chosen for a body: one that frames it whole, and the direction it faces.
#pragma once

#include <Eigen/Core>

#include "body/body_model.h"
#include "common/camera.h"

namespace at {

// A camera level with the body's middle, in front of where it faces, at the distance that shows
// all of it standing on the floor with a margin. `skin`: the posed skin vertices; `facing`: the
// direction the body faces (projected onto the floor). Vertical field of view in degrees.
// `elevationDegrees` raises the camera above the body's middle, looking down at it.
Camera cameraFramingBody(int width, int height, const Vertices& skin, const Eigen::Vector3d& facing,
                         double verticalFovDegrees = 40.0, double elevationDegrees = 0.0);
// The direction a pose's body faces: the root rotation applied to the model's front (+Z).
Eigen::Vector3d bodyFacing(const BodyPose& pose);

}  // namespace at
