#include "body/smpl_npz.h"

#include <algorithm>
#include <cmath>

#include "body/npz.h"
#include "common/error.h"

namespace at {

BodyModel loadSmplNpz(const std::string& path) {
  const auto arrays = readNpz(path);
  auto get = [&](const char* key, std::size_t dims) -> const NpyArray& {
    auto it = arrays.find(key);
    if (it == arrays.end()) throw InputError(path, 0, std::string("no '") + key + "' array (not an SMPL model file?)");
    if (it->second.shape.size() != dims)
      throw InputError(path, 0, std::string("'") + key + "' has " + std::to_string(it->second.shape.size()) + " dimensions, expected " + std::to_string(dims));
    return it->second;
  };
  const NpyArray& vt = get("v_template", 2);
  const std::size_t n = vt.shape[0];
  if (vt.shape[1] != 3 || n == 0) throw InputError(path, 0, "'v_template' must be N x 3");
  const NpyArray& weights = get("weights", 2);
  if (weights.shape[0] != n || weights.shape[1] != kBodyJoints)
    throw InputError(path, 0, "'weights' must be " + std::to_string(n) + " x 24");
  const NpyArray& reg = get("J_regressor", 2);
  if (reg.shape[0] != kBodyJoints || reg.shape[1] != n) throw InputError(path, 0, "'J_regressor' must be 24 x " + std::to_string(n));
  const NpyArray& kin = get("kintree_table", 2);
  if (kin.shape[0] != 2 || kin.shape[1] != kBodyJoints) throw InputError(path, 0, "'kintree_table' must be 2 x 24");
  const NpyArray& f = get("f", 2);
  if (f.shape[1] != 3) throw InputError(path, 0, "'f' must be F x 3");

  BodyModel m;
  m.name = "smpl";
  m.skinVertices = static_cast<int>(n);
  m.templateVertices.resize(static_cast<Eigen::Index>(n), 3);
  for (std::size_t i = 0; i < 3 * n; ++i) {
    if (!std::isfinite(vt.values[i])) throw InputError(path, 0, "'v_template' has non-finite values");
    m.templateVertices.data()[i] = static_cast<float>(vt.values[i]);
  }
  if (arrays.count("shapedirs")) {
    const NpyArray& sd = get("shapedirs", 3);
    if (sd.shape[0] != n || sd.shape[1] != 3) throw InputError(path, 0, "'shapedirs' must be N x 3 x K");
    const std::size_t k = sd.shape[2];
    for (std::size_t b = 0; b < k; ++b) {
      ShapeDirection d;
      d.linear = static_cast<int>(b);
      for (std::size_t i = 0; i < n; ++i) {
        d.vertex.push_back(static_cast<int>(i));
        d.offset.emplace_back(static_cast<float>(sd.values[(i * 3 + 0) * k + b]), static_cast<float>(sd.values[(i * 3 + 1) * k + b]),
                              static_cast<float>(sd.values[(i * 3 + 2) * k + b]));
      }
      m.shapeDirections.push_back(std::move(d));
      m.shapeParameters.push_back({"beta" + std::to_string(b), -3.0, 3.0, 0.0, "SMPL shape coefficient"});
    }
  }
  if (arrays.count("posedirs")) {
    const NpyArray& pd = get("posedirs", 3);
    if (pd.shape[0] != n || pd.shape[1] != 3 || pd.shape[2] != 9 * (kBodyJoints - 1))
      throw InputError(path, 0, "'posedirs' must be N x 3 x 207");
    m.poseDirections.resize(static_cast<Eigen::Index>(3 * n), 9 * (kBodyJoints - 1));
    for (std::size_t r = 0; r < 3 * n; ++r)
      for (int c = 0; c < 9 * (kBodyJoints - 1); ++c) m.poseDirections(r, c) = static_cast<float>(pd.values[r * 207 + c]);
  }
  m.skinWeights.resize(n);
  m.parts.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::array<double, kBodyJoints> w;
    std::copy_n(&weights.values[i * kBodyJoints], kBodyJoints, w.begin());
    if (!strongestInfluences(w, m.skinWeights[i])) throw InputError(path, 0, "vertex " + std::to_string(i) + " has no skinning weight");
    m.parts[i] = bodyPartOfJoint(m.skinWeights[i][0].joint);
  }
  for (int j = 0; j < kBodyJoints; ++j) {
    for (std::size_t i = 0; i < n; ++i) {
      const double w = reg.values[j * n + i];
      if (w != 0.0) m.jointRegressor[j].push_back({static_cast<int>(i), static_cast<float>(w)});
    }
    const double p = kin.values[j];
    m.parents[j] = (j == 0 || p < 0 || p >= kBodyJoints) ? -1 : static_cast<int>(p);
  }
  for (std::size_t t = 0; t < f.shape[0]; ++t) {
    Eigen::Vector3i tri;
    for (int c = 0; c < 3; ++c) {
      const double v = f.values[t * 3 + c];
      if (v < 0 || v >= static_cast<double>(n)) throw InputError(path, 0, "face " + std::to_string(t) + " indexes a missing vertex");
      tri[c] = static_cast<int>(v);
    }
    m.triangles.push_back(tri);
  }
  // SMPL files carry no UVs: one UV vertex per vertex, at (0, 0), until a UV map is given.
  m.uvVertexSource.resize(n);
  for (std::size_t i = 0; i < n; ++i) m.uvVertexSource[i] = static_cast<int>(i);
  m.uvs.assign(n, Eigen::Vector2f::Zero());
  m.uvTriangles = m.triangles;
  validateBodyModel(m, path);
  return m;
}

}  // namespace at
