// The body model in SMPL layout (DESIGN.md "Body model"): a template mesh, shape directions with
// named shape parameters, linear-blend-skinning weights on the smpl-24 joints, a joint regressor
// (joints as means of anchor vertices, so they follow the shape), triangles, UVs on vertices split
// at UV seams, and per-vertex body-part labels. Built from the CC0 MakeHuman assets by default, or
// loaded from an SMPL .npz; the posing code below is the same for both.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace at {

constexpr int kBodyJoints = 24;  // smpl-24

// The semantic parts the texture step needs (the paper's DensePose-like labels).
enum class BodyPart : std::uint8_t {
  Head, Neck, Torso, LUpperArm, RUpperArm, LLowerArm, RLowerArm, LHand, RHand,
  LThigh, RThigh, LShin, RShin, LFoot, RFoot, Count
};
const char* bodyPartName(BodyPart p);
// The part whose skin a smpl-24 joint moves (the labels come from each vertex's strongest joint).
BodyPart bodyPartOfJoint(int joint);

struct ShapeParameter {
  std::string name;
  double minimum = 0.0, maximum = 1.0, fallback = 0.5;  // fallback: the default value
  std::string description;
};

// One shape direction (a sparse vertex offset field, metres) and how shape parameters weigh it.
struct ShapeDirection {
  std::vector<int> vertex;                 // indices into the model's vertices
  std::vector<Eigen::Vector3f> offset;
  // MakeHuman: the weight is the sum over `factorSets` of the product of the named factors
  // (one set per target file that has these offsets). SMPL: the weight is parameter `linear`.
  std::vector<std::vector<std::string>> factorSets;
  int linear = -1;
};

struct SkinWeight {
  int joint;
  float weight;
};

struct BodyModel {
  std::string name;
  // Vertices: the skin first (`skinVertices` of them), then anchor vertices that only place joints
  // (MakeHuman's joint cubes). Metres, +Y up.
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> templateVertices;
  int skinVertices = 0;
  std::vector<ShapeParameter> shapeParameters;
  std::vector<ShapeDirection> shapeDirections;
  // Pose blend shapes (SMPL's posedirs: skin x 3 rows by 207 columns); empty for MakeHuman.
  Eigen::MatrixXf poseDirections;
  // Up to 4 influences per skin vertex, weights summing to 1.
  std::vector<std::array<SkinWeight, 4>> skinWeights;
  // Joint regressor: joint j = sum of weight * vertex over its entries.
  std::array<std::vector<std::pair<int, float>>, kBodyJoints> jointRegressor;
  std::array<int, kBodyJoints> parents{};
  std::vector<Eigen::Vector3i> triangles;      // on skin vertices (the closed surface)
  // Render mesh: vertices split where UVs differ.
  std::vector<int> uvVertexSource;             // split vertex -> skin vertex
  std::vector<Eigen::Vector2f> uvs;            // per split vertex, [0,1] with v up (OBJ convention)
  std::vector<Eigen::Vector3i> uvTriangles;    // on split vertices, same order as `triangles`
  std::vector<BodyPart> parts;                 // per skin vertex

  int shapeIndex(const std::string& parameter) const;
  // Parameter values (defaults where not given) -> weight of each shape direction.
  std::vector<double> directionWeights(const std::vector<double>& parameters) const;
  std::vector<double> defaultShape() const;
};

// "height=0.6, weight=0.4" -> all parameter values (defaults for the ones not named). Throws
// std::invalid_argument naming an unknown parameter, a bad entry or a value out of its range.
std::vector<double> parseShapeParameters(const BodyModel& m, const std::string& text);

using Vertices = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using JointPositions = std::array<Eigen::Vector3d, kBodyJoints>;
using BodyPose = std::array<Eigen::Vector3d, kBodyJoints>;  // axis-angle per joint, relative to parent
// The rest pose (all rotations zero). Note: a BodyPose{} is not zeroed (Eigen leaves it as is).
inline BodyPose restPose() {
  BodyPose p;
  for (auto& r : p) r.setZero();
  return p;
}

// Shaped rest mesh (eq. 1 without the pose term): template + sum of weighted shape directions.
Vertices shapedVertices(const BodyModel& m, const std::vector<double>& shape);
// Area-weighted vertex normals of the closed skin surface (one per skin vertex, unit length).
std::vector<Eigen::Vector3f> skinNormals(const BodyModel& m, const Vertices& v);
// The shaped mesh with its skin moved along its normals by `offsets` (metres per skin vertex:
// clothing and hair over the body, Video Avatars' offsets; empty: unchanged). The anchor vertices
// stay, so the joints (regressJoints of the plain shaped mesh) do not move with the clothes.
// Throws std::invalid_argument when the offsets are neither empty nor one per skin vertex.
Vertices withSurfaceOffsets(const BodyModel& m, const Vertices& shaped, const std::vector<float>& offsets);
// Joints regressed from a (shaped) mesh (eq. 3).
JointPositions regressJoints(const BodyModel& m, const Vertices& v);

// Global rigid transform of each joint for a pose, given rest joints: forward kinematics.
struct PosedSkeleton {
  std::array<Eigen::Isometry3d, kBodyJoints> world;  // joint frame -> world
  JointPositions joints;                              // posed joint positions
};
PosedSkeleton forwardKinematics(const BodyModel& m, const JointPositions& rest, const BodyPose& pose,
                                const Eigen::Vector3d& translation = Eigen::Vector3d::Zero());
// Per-joint skinning transforms (eq. 2's G_k(theta) G_k(0)^-1): rest joint frame -> posed world.
using SkinningTransforms = std::array<Eigen::Matrix<float, 3, 4>, kBodyJoints>;
SkinningTransforms skinningTransforms(const JointPositions& rest, const PosedSkeleton& posed);
// The shaped skin vertices plus SMPL's pose blend shapes (just the skin when the model has none).
Vertices poseBlendedVertices(const BodyModel& m, const Vertices& shaped, const BodyPose& pose);
// Linear blend skinning of the skin vertices (eq. 2), with pose blend shapes when the model has them.
Vertices skin(const BodyModel& m, const Vertices& shaped, const JointPositions& rest, const PosedSkeleton& posed,
              const BodyPose& pose);

// The 4 strongest of a vertex's per-joint weights, normalised; false when they sum to nothing.
bool strongestInfluences(const std::array<double, kBodyJoints>& weights, std::array<SkinWeight, 4>& out);

// Checks sizes and indices; throws InputError naming `source` and what is wrong.
void validateBodyModel(const BodyModel& m, const std::string& source);

}  // namespace at
