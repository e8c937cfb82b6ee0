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
// The body-pose JSON export, written piece by piece (what motionenc streams):
// {"format": "actiontransfer.body-pose", "version": 1, "model": NAME, "fps": F, "joints": [24 names],
//  "frames": [{"shape": [...], "rotations": [24 x [rx, ry, rz]], "translation": [x, y, z],
//              "joints": [24 x [x, y, z]]}, ...]}
std::string poseJsonHeader(const std::string& model, double fps);
std::string poseJsonFrame(const std::vector<double>& shape, const BodyPose& rotations, const Eigen::Vector3d& translation,
                          const JointPositions& joints, bool first);
std::string poseJsonFooter();

// Throws InputError naming the file and frame.
std::vector<PoseFrame> readPoseJson(const std::string& path);
std::vector<PoseFrame> parsePoseJson(const std::string& text, const std::string& source);

}  // namespace at
