// Wavefront OBJ export of a posed body (with UVs), and the pose JSON that `model export` reads:
// {"frames": [{"rotations": [[rx, ry, rz] x 24], "translation": [x, y, z]}, ...]} (axis-angle per
// smpl-24 joint relative to its parent, metres; other fields are ignored).
#pragma once

#include <string>
#include <vector>

#include "body/body_model.h"

namespace at {

std::string objText(const BodyModel& m, const Vertices& skinVertices, const std::string& comment = "");
void writeObj(const std::string& path, const BodyModel& m, const Vertices& skinVertices, const std::string& comment = "");

struct PoseFrame {
  BodyPose rotations = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};
// Throws InputError naming the file and frame.
std::vector<PoseFrame> readPoseJson(const std::string& path);
std::vector<PoseFrame> parsePoseJson(const std::string& text, const std::string& source);

}  // namespace at
