#include "body/body_model.h"

#include <cmath>
#include <map>
#include <sstream>
#include <algorithm>
#include <stdexcept>

#include "common/error.h"
#include "common/text.h"

namespace at {

const char* bodyPartName(BodyPart p) {
  static const char* names[] = {"head",        "neck",        "torso",       "left_upper_arm", "right_upper_arm",
                                "left_lower_arm", "right_lower_arm", "left_hand", "right_hand",  "left_thigh",
                                "right_thigh", "left_shin",   "right_shin",  "left_foot",      "right_foot"};
  const int i = static_cast<int>(p);
  return i >= 0 && i < static_cast<int>(BodyPart::Count) ? names[i] : "unknown";
}

BodyPart bodyPartOfJoint(int joint) {
  switch (joint) {
    case 15: return BodyPart::Head;
    case 12: return BodyPart::Neck;
    case 16: return BodyPart::LUpperArm;
    case 17: return BodyPart::RUpperArm;
    case 18: return BodyPart::LLowerArm;
    case 19: return BodyPart::RLowerArm;
    case 20: case 22: return BodyPart::LHand;
    case 21: case 23: return BodyPart::RHand;
    case 1: return BodyPart::LThigh;
    case 2: return BodyPart::RThigh;
    case 4: return BodyPart::LShin;
    case 5: return BodyPart::RShin;
    case 7: case 10: return BodyPart::LFoot;
    case 8: case 11: return BodyPart::RFoot;
    default: return BodyPart::Torso;  // pelvis, spine, collars
  }
}

int BodyModel::shapeIndex(const std::string& parameter) const {
  for (std::size_t i = 0; i < shapeParameters.size(); ++i)
    if (shapeParameters[i].name == parameter) return static_cast<int>(i);
  return -1;
}

std::vector<double> BodyModel::defaultShape() const {
  std::vector<double> v;
  for (const auto& p : shapeParameters) v.push_back(p.fallback);
  return v;
}

std::vector<double> parseShapeParameters(const BodyModel& m, const std::string& text) {
  std::vector<double> values = m.defaultShape();
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    while (!item.empty() && item.front() == ' ') item.erase(0, 1);
    while (!item.empty() && item.back() == ' ') item.pop_back();
    if (item.empty()) continue;
    const auto eq = item.find('=');
    double v;
    if (eq == std::string::npos || !parseFiniteDouble(item.substr(eq + 1), v))
      throw std::invalid_argument("shape entry '" + item + "' is not NAME=VALUE");
    const int k = m.shapeIndex(item.substr(0, eq));
    if (k < 0) {
      std::string known;
      for (const auto& p : m.shapeParameters) known += " " + p.name;
      throw std::invalid_argument("unknown shape parameter '" + item.substr(0, eq) + "' (known:" + known + ")");
    }
    const auto& p = m.shapeParameters[k];
    if (v < p.minimum || v > p.maximum)
      throw std::invalid_argument(p.name + " must be between " + std::to_string(p.minimum) + " and " + std::to_string(p.maximum));
    values[k] = v;
  }
  return values;
}

namespace {
// MakeHuman's macro weighting (notes/makehuman.md): every parameter gives factors for its tokens,
// a target's weight is the product of its tokens' factors.
std::map<std::string, double> macroFactors(const BodyModel& m, const std::vector<double>& p) {
  std::map<std::string, double> f;
  auto value = [&](const char* name, double fallback) {
    const int i = m.shapeIndex(name);
    return i >= 0 && i < static_cast<int>(p.size()) ? std::clamp(p[i], 0.0, 1.0) : fallback;
  };
  const double g = value("gender", 0.5);
  f["male"] = g;
  f["female"] = 1 - g;
  const double a = value("age", 0.5);
  double baby = 0, child = 0, young = 0, old = 0;
  if (a < 0.1875) {
    child = a / 0.1875;
    baby = 1 - child;
  } else if (a < 0.5) {
    young = (a - 0.1875) / (0.5 - 0.1875);
    child = 1 - young;
  } else {
    old = (a - 0.5) / 0.5;
    young = 1 - old;
  }
  f["baby"] = baby;
  f["child"] = child;
  f["young"] = young;
  f["old"] = old;
  auto threeWay = [&](const char* name, const char* lo, const char* mid, const char* hi) {
    const double x = value(name, 0.5);
    const double mn = std::max(0.0, 1 - 2 * x), mx = std::max(0.0, 2 * x - 1);
    f[lo] = mn;
    f[hi] = mx;
    if (mid) f[mid] = 1 - mn - mx;
  };
  threeWay("muscle", "minmuscle", "averagemuscle", "maxmuscle");
  threeWay("weight", "minweight", "averageweight", "maxweight");
  threeWay("height", "minheight", nullptr, "maxheight");
  threeWay("proportions", "uncommonproportions", nullptr, "idealproportions");
  double af = value("african", 1.0 / 3), as = value("asian", 1.0 / 3), ca = value("caucasian", 1.0 / 3);
  const double sum = af + as + ca;
  if (sum <= 1e-9) af = as = ca = 1.0 / 3;
  else af /= sum, as /= sum, ca /= sum;
  f["african"] = af;
  f["asian"] = as;
  f["caucasian"] = ca;
  f["universal"] = 1.0;
  return f;
}
}  // namespace

std::vector<double> BodyModel::directionWeights(const std::vector<double>& parameters) const {
  std::vector<double> p = defaultShape();
  for (std::size_t i = 0; i < parameters.size() && i < p.size(); ++i) p[i] = parameters[i];
  std::vector<double> w(shapeDirections.size(), 0.0);
  bool macro = false;
  for (const auto& d : shapeDirections) macro |= !d.factorSets.empty();
  const auto factors = macro ? macroFactors(*this, p) : std::map<std::string, double>{};
  for (std::size_t k = 0; k < shapeDirections.size(); ++k) {
    const ShapeDirection& d = shapeDirections[k];
    if (d.linear >= 0) {
      w[k] = d.linear < static_cast<int>(p.size()) ? p[d.linear] : 0.0;
      continue;
    }
    for (const auto& set : d.factorSets) {
      double prod = 1.0;
      for (const auto& token : set) {
        auto it = factors.find(token);
        prod *= it == factors.end() ? 0.0 : it->second;
      }
      w[k] += prod;
    }
  }
  return w;
}

Vertices shapedVertices(const BodyModel& m, const std::vector<double>& shape) {
  Vertices v = m.templateVertices;
  const std::vector<double> w = m.directionWeights(shape);
  for (std::size_t k = 0; k < m.shapeDirections.size(); ++k) {
    if (std::abs(w[k]) < 1e-9) continue;
    const ShapeDirection& d = m.shapeDirections[k];
    const float wk = static_cast<float>(w[k]);
    for (std::size_t i = 0; i < d.vertex.size(); ++i) v.row(d.vertex[i]) += wk * d.offset[i].transpose();
  }
  return v;
}

std::vector<Eigen::Vector3f> skinNormals(const BodyModel& m, const Vertices& v) {
  std::vector<Eigen::Vector3f> normals(m.skinVertices, Eigen::Vector3f::Zero());
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3f a = v.row(t[0]), b = v.row(t[1]), c = v.row(t[2]);
    const Eigen::Vector3f n = (b - a).cross(c - a);  // twice the area, along the normal
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  for (Eigen::Vector3f& n : normals) {
    const float length = n.norm();
    n = length > 0 ? Eigen::Vector3f(n / length) : Eigen::Vector3f::UnitY();
  }
  return normals;
}

Vertices withSurfaceOffsets(const BodyModel& m, const Vertices& shaped, const std::vector<float>& offsets) {
  if (offsets.empty()) return shaped;
  if (static_cast<int>(offsets.size()) != m.skinVertices)
    throw std::invalid_argument("surface offsets: " + std::to_string(offsets.size()) + " values for a body of " +
                                std::to_string(m.skinVertices) + " skin vertices");
  const std::vector<Eigen::Vector3f> normals = skinNormals(m, shaped);
  Vertices out = shaped;
  for (int i = 0; i < m.skinVertices; ++i) out.row(i) += offsets[i] * normals[i].transpose();
  return out;
}

JointPositions regressJoints(const BodyModel& m, const Vertices& v) {
  JointPositions j;
  for (int k = 0; k < kBodyJoints; ++k) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (const auto& [index, weight] : m.jointRegressor[k]) p += weight * v.row(index).transpose().cast<double>();
    j[k] = p;
  }
  return j;
}

PosedSkeleton forwardKinematics(const BodyModel& m, const JointPositions& rest, const BodyPose& pose,
                                const Eigen::Vector3d& translation) {
  PosedSkeleton out;
  for (int k = 0; k < kBodyJoints; ++k) {
    const double angle = pose[k].norm();
    const Eigen::Matrix3d r = angle < 1e-12 ? Eigen::Matrix3d::Identity()
                                            : Eigen::AngleAxisd(angle, pose[k] / angle).toRotationMatrix();
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.linear() = r;
    const int p = m.parents[k];
    local.translation() = p < 0 ? Eigen::Vector3d(rest[k] + translation) : Eigen::Vector3d(rest[k] - rest[p]);
    out.world[k] = p < 0 ? local : out.world[p] * local;
    out.joints[k] = out.world[k].translation();
  }
  return out;
}

SkinningTransforms skinningTransforms(const JointPositions& rest, const PosedSkeleton& posed) {
  // world(joint) * inverse(rest translation of the joint).
  SkinningTransforms a;
  for (int k = 0; k < kBodyJoints; ++k) {
    Eigen::Isometry3d t = posed.world[k];
    t.translation() -= t.linear() * rest[k];
    a[k] = t.matrix().topRows<3>().cast<float>();
  }
  return a;
}

Vertices poseBlendedVertices(const BodyModel& m, const Vertices& shaped, const BodyPose& pose) {
  Vertices v = shaped.topRows(m.skinVertices);
  if (m.poseDirections.size() == 0) return v;
  // SMPL's pose blend shapes: posedirs * (R(theta_k) - I) for the 23 non-root joints.
  Eigen::VectorXf feature(9 * (kBodyJoints - 1));
  for (int k = 1; k < kBodyJoints; ++k) {
    const double angle = pose[k].norm();
    Eigen::Matrix3f r = angle < 1e-12 ? Eigen::Matrix3f::Identity()
                                      : Eigen::AngleAxisf(static_cast<float>(angle), (pose[k] / angle).cast<float>()).toRotationMatrix();
    r -= Eigen::Matrix3f::Identity();
    for (int e = 0; e < 9; ++e) feature[9 * (k - 1) + e] = r(e / 3, e % 3);
  }
  const Eigen::VectorXf delta = m.poseDirections * feature;
  for (int i = 0; i < m.skinVertices; ++i) v.row(i) += delta.segment<3>(3 * i).transpose();
  return v;
}

Vertices skin(const BodyModel& m, const Vertices& shaped, const JointPositions& rest, const PosedSkeleton& posed,
              const BodyPose& pose) {
  const SkinningTransforms a = skinningTransforms(rest, posed);
  const Vertices v = poseBlendedVertices(m, shaped, pose);
  const int n = m.skinVertices;
  Vertices out(n, 3);
  for (int i = 0; i < n; ++i) {
    const auto& w = m.skinWeights[i];
    Eigen::Matrix<float, 3, 4> t = w[0].weight * a[w[0].joint];
    for (int k = 1; k < 4; ++k)
      if (w[k].weight != 0.0f) t += w[k].weight * a[w[k].joint];
    out.row(i) = (t.leftCols<3>() * v.row(i).transpose() + t.col(3)).transpose();
  }
  return out;
}

bool strongestInfluences(const std::array<double, kBodyJoints>& weights, std::array<SkinWeight, 4>& out) {
  std::array<int, kBodyJoints> order;
  for (int j = 0; j < kBodyJoints; ++j) order[j] = j;
  std::partial_sort(order.begin(), order.begin() + 4, order.end(), [&](int a, int b) { return weights[a] > weights[b]; });
  double sum = 0;
  for (int k = 0; k < 4; ++k) sum += std::max(0.0, weights[order[k]]);
  if (!(sum > 0)) return false;
  for (int k = 0; k < 4; ++k) out[k] = {order[k], static_cast<float>(std::max(0.0, weights[order[k]]) / sum)};
  return true;
}

void validateBodyModel(const BodyModel& m, const std::string& source) {
  auto fail = [&](const std::string& what) { throw InputError(source, 0, what); };
  const int nv = static_cast<int>(m.templateVertices.rows());
  if (m.skinVertices <= 0 || m.skinVertices > nv) fail("skin vertex count out of range");
  if (static_cast<int>(m.skinWeights.size()) != m.skinVertices) fail("skinning weights for " + std::to_string(m.skinWeights.size()) + " of " + std::to_string(m.skinVertices) + " vertices");
  if (static_cast<int>(m.parts.size()) != m.skinVertices) fail("part labels do not match the vertices");
  for (const auto& w : m.skinWeights)
    for (const auto& s : w)
      if (s.joint < 0 || s.joint >= kBodyJoints || !std::isfinite(s.weight)) fail("skinning weight with a bad joint or value");
  for (const auto& t : m.triangles)
    if ((t.array() < 0).any() || (t.array() >= m.skinVertices).any()) fail("triangle index out of range");
  if (m.uvTriangles.size() != m.triangles.size()) fail("UV triangles do not match the triangles");
  if (m.uvs.size() != m.uvVertexSource.size()) fail("UV vertices do not match their sources");
  for (const auto& t : m.uvTriangles)
    if ((t.array() < 0).any() || (t.array() >= static_cast<int>(m.uvs.size())).any()) fail("UV triangle index out of range");
  for (int s : m.uvVertexSource)
    if (s < 0 || s >= m.skinVertices) fail("UV vertex source out of range");
  for (int k = 0; k < kBodyJoints; ++k) {
    if (m.jointRegressor[k].empty()) fail("joint " + std::to_string(k) + " has no regressor");
    for (const auto& [i, w] : m.jointRegressor[k])
      if (i < 0 || i >= nv || !std::isfinite(w)) fail("joint regressor index out of range");
    if (m.parents[k] >= k) fail("joint parents must come before their children");
  }
  for (const auto& d : m.shapeDirections) {
    if (d.vertex.size() != d.offset.size()) fail("shape direction sizes differ");
    for (int i : d.vertex)
      if (i < 0 || i >= nv) fail("shape direction vertex out of range");
  }
  if (m.poseDirections.size() > 0 && (m.poseDirections.rows() != 3 * m.skinVertices || m.poseDirections.cols() != 9 * (kBodyJoints - 1)))
    fail("pose blend shapes have the wrong size");
}

}  // namespace at
