#include "body/makehuman.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/text.h"

namespace at {

namespace {
constexpr double kUnit = 0.1;  // MakeHuman's decimetres to metres

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the file (is the MakeHuman data folder right?)");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json readJson(const std::string& path) {
  try {
    return nlohmann::json::parse(readFile(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("invalid JSON: ") + e.what());
  }
}

struct Obj {
  std::vector<Eigen::Vector3f> v;
  std::vector<Eigen::Vector2f> vt;
  struct Face {
    std::vector<int> v, vt;
  };
  std::vector<Face> bodyFaces;
};

// Calls `each(line, lineNumber)` for every line of a whole file's text.
template <typename Each>
void forEachLine(const std::string& text, Each each) {
  std::size_t pos = 0;
  int lineNo = 0;
  while (pos < text.size()) {
    const std::size_t nl = std::min(text.find('\n', pos), text.size());
    each(std::string_view(text.data() + pos, nl - pos), ++lineNo);
    pos = nl + 1;
  }
}

Obj readObj(const std::string& path) {
  const std::string text = readFile(path);
  Obj obj;
  std::string group;
  forEachLine(text, [&](std::string_view line, int lineNo) {
    const auto f = splitWhitespace(line);
    if (f.empty()) return;
    auto num = [&](std::string_view s) {
      double d;
      if (!parseFiniteDouble(s, d)) throw InputError(path, lineNo, "'" + std::string(s) + "' is not a number");
      return d;
    };
    if (f[0] == "v" && f.size() >= 4) {
      obj.v.emplace_back(num(f[1]), num(f[2]), num(f[3]));
    } else if (f[0] == "vt" && f.size() >= 3) {
      obj.vt.emplace_back(num(f[1]), num(f[2]));
    } else if (f[0] == "g") {
      group = f.size() > 1 ? std::string(f[1]) : "";
    } else if (f[0] == "f" && group == "body") {
      Obj::Face face;
      for (std::size_t k = 1; k < f.size(); ++k) {
        const auto slash = f[k].find('/');
        if (slash == std::string_view::npos) throw InputError(path, lineNo, "body face without UVs");
        face.v.push_back(static_cast<int>(num(f[k].substr(0, slash))) - 1);
        const auto rest = f[k].substr(slash + 1);
        face.vt.push_back(static_cast<int>(num(rest.substr(0, rest.find('/')))) - 1);
      }
      if (face.v.size() < 3) throw InputError(path, lineNo, "face with fewer than 3 corners");
      obj.bodyFaces.push_back(std::move(face));
    }
  });
  if (obj.bodyFaces.empty()) throw InputError(path, 0, "no faces in group 'body'");
  return obj;
}

// smpl-24 joints as MakeHuman rig joints (vertex sets whose mean is the joint).
const std::array<std::vector<std::string>, kBodyJoints> kJointAnchors = {{
    {"spine05____head"}, {"upperleg01.L____head"}, {"upperleg01.R____head"}, {"spine03____head"},
    {"lowerleg01.L____head"}, {"lowerleg01.R____head"}, {"spine02____head"}, {"foot.L____head"},
    {"foot.R____head"}, {"spine02____head", "spine01____head"},
    {"toe1-1.L____head", "toe2-1.L____head", "toe3-1.L____head", "toe4-1.L____head", "toe5-1.L____head"},
    {"toe1-1.R____head", "toe2-1.R____head", "toe3-1.R____head", "toe4-1.R____head", "toe5-1.R____head"},
    {"neck01____head"}, {"clavicle.L____head"}, {"clavicle.R____head"}, {"head____head"},
    {"upperarm01.L____head"}, {"upperarm01.R____head"}, {"lowerarm01.L____head"}, {"lowerarm01.R____head"},
    {"wrist.L____head"}, {"wrist.R____head"}, {"finger3-1.L____head"}, {"finger3-1.R____head"},
}};
const std::array<int, kBodyJoints> kSmplParents = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};

// Which smpl-24 joint moves the skin of a MakeHuman bone (its weights are pooled there).
int pooledJoint(const std::string& bone) {
  const bool left = bone.size() > 2 && bone.compare(bone.size() - 2, 2, ".L") == 0;
  const bool right = bone.size() > 2 && bone.compare(bone.size() - 2, 2, ".R") == 0;
  auto side = [&](int l, int r) { return left ? l : right ? r : -1; };
  auto starts = [&](const char* p) { return bone.rfind(p, 0) == 0; };
  if (starts("root") || starts("spine05") || starts("spine04") || starts("pelvis")) return 0;
  if (starts("upperleg")) return side(1, 2);
  if (starts("spine03")) return 3;
  if (starts("lowerleg")) return side(4, 5);
  if (starts("spine02")) return 6;
  if (starts("foot")) return side(7, 8);
  if (starts("spine01") || starts("breast")) return 9;
  if (starts("toe")) return side(10, 11);
  if (starts("neck")) return 12;
  if (starts("clavicle") || starts("shoulder")) return side(13, 14);
  if (starts("upperarm")) return side(16, 17);
  if (starts("lowerarm")) return side(18, 19);
  if (starts("wrist") || starts("metacarpal")) return side(20, 21);
  if (starts("finger")) return side(22, 23);
  return 15;  // head, jaw, eyes, tongue and the facial bones
}

// MakeHuman's base mesh holds its hands flat, the fingers straight and spread: hanging at the
// side they read as claws. A relaxed hand (the resting posture of the hand: the fingers drawn
// together and bent a little at each joint) is posed into the template with MakeHuman's own
// finger bones and weights, as linear blend skinning would pose it; every smpl-24 joint stays
// where it was (the hand joint is the middle finger's knuckle, which that finger turns about).
// Each finger first turns about its knuckle, along the palm's plane, part of the way towards the
// middle finger's direction; then its three bones bend towards the palm about one axis. The
// shape directions are posed with it, so a shaped hand is the shaped flat hand relaxed.
struct FingerBend {
  double towardsMiddle = 0.5;                 // of each finger's angle from the middle finger
  std::array<double, 3> bend{15, 20, 10};     // degrees at the knuckle, the middle and the last joint
};

struct Rigid {  // x -> r x + t
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

class RelaxedHands {
 public:
  using Joint = std::function<Eigen::Vector3d(const std::string&)>;
  // `v`: base.obj's vertices (the template before any shape); `weights`: the rig's.
  RelaxedHands(const std::vector<Eigen::Vector3f>& v, int skin, const nlohmann::json& skel, const nlohmann::json& weights,
               const std::string& dir, const FingerBend& bend = {})
      : skin_(skin), bend_(bend), influence_(skin), total_(skin, 0.0) {
    const auto& joints = skel.at("joints");
    const Joint joint = [&](const std::string& name) {
      if (!joints.contains(name)) throw InputError(dir + "/rigs/default.mhskel", 0, "no joint '" + name + "'");
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int count = 0;
      const bool first = !helpers_.count(name);
      for (int i : joints.at(name)) {
        if (i < 0 || i >= static_cast<int>(v.size())) throw InputError(dir + "/rigs/default.mhskel", 0, "joint vertex out of range");
        sum += v[i].cast<double>(), ++count;
        if (first) helpers_[name].push_back(i);
      }
      if (!count) throw InputError(dir + "/rigs/default.mhskel", 0, "joint '" + name + "' has no vertices");
      return Eigen::Vector3d(sum / count);
    };
    for (const char* side : {".L", ".R"}) {
      const Eigen::Vector3d wrist = joint(std::string("wrist") + side + "____head");
      Eigen::Vector3d normal = (joint(name(2, 1, side, "head")) - wrist).cross(joint(name(5, 1, side, "head")) - wrist).normalized();
      // The palm's side: where the fingers already curl to.
      double curl = 0;
      for (int f = 2; f <= 5; ++f) {
        const Eigen::Vector3d u = (joint(name(f, 1, side, "tail")) - joint(name(f, 1, side, "head"))).normalized();
        const Eigen::Vector3d distal = joint(name(f, 3, side, "tail")) - joint(name(f, 1, side, "tail"));
        curl += (distal - distal.dot(u) * u).dot(normal);
      }
      if (curl < 0) normal = -normal;
      const Eigen::Vector3d middle = joint(name(3, 1, side, "tail")) - joint(name(3, 1, side, "head"));
      const Eigen::Vector3d middleInPalm = (middle - middle.dot(normal) * normal).normalized();
      for (int f = 2; f <= 5; ++f) {
        Finger finger;
        finger.side = side;
        finger.number = f;
        const Eigen::Vector3d u = joint(name(f, 1, side, "tail")) - joint(name(f, 1, side, "head"));
        const Eigen::Vector3d inPalm = (u - u.dot(normal) * normal).normalized();
        const double apart = std::atan2(inPalm.cross(middleInPalm).dot(normal), inPalm.dot(middleInPalm));
        finger.together = Eigen::AngleAxisd(bend_.towardsMiddle * apart, normal).toRotationMatrix();
        finger.axis = (finger.together * u).cross(normal).normalized();  // turning about it moves the finger towards the palm
        fingers_.push_back(finger);
      }
    }
    bones_ = transforms(joint);
    for (const auto& [bone, list] : weights.at("weights").items()) {
      const auto it = bones_.find(bone);
      for (const auto& pair : list) {
        const int i = pair.at(0).get<int>();
        const double w = pair.at(1).get<double>();
        if (i < 0 || i >= skin || !(w > 0)) continue;
        total_[i] += w;
        if (it != bones_.end()) influence_[i].push_back({bone, w});
      }
    }
  }

  // The template's skin vertices (base.obj's, as given to the constructor) posed.
  void pose(std::vector<Eigen::Vector3f>& v) const {
    for (int i = 0; i < skin_; ++i) v[i] = blend(i, bones_, v[i].cast<double>()).cast<float>();
  }

  // A shape direction's offsets as the posed hand takes them: a skin vertex's offset turns with
  // its bones, and where the shape moves a finger's joints, the fingers turn about where they are
  // then. `helper` gives the offset of a rig joint's vertex (zero where the target has none).
  void turnOffsets(std::vector<int>& index, std::vector<Eigen::Vector3f>& offset, const std::function<Eigen::Vector3d(int)>& helper) const {
    const Joint moved = [&](const std::string& name) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      const std::vector<int>& ids = helpers_.at(name);
      for (int i : ids) sum += helper(i);
      return Eigen::Vector3d(sum / static_cast<double>(ids.size()));
    };
    // The bones' translations are linear in their joints' places: with the joints' offsets in
    // place of the joints, they are what the shape adds (blended at the origin below: the
    // rotations act on the offset itself, through linear()).
    const std::map<std::string, Rigid> shift = transforms(moved);
    std::map<int, std::size_t> listed;
    for (std::size_t k = 0; k < index.size(); ++k) listed[index[k]] = k;
    for (int i = 0; i < skin_; ++i) {
      if (influence_[i].empty()) continue;
      const auto at = listed.find(i);
      const Eigen::Vector3d o = at == listed.end() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(offset[at->second].cast<double>());
      const Eigen::Vector3d turned = linear(i) * o + blend(i, shift, Eigen::Vector3d::Zero(), 0.0);
      if (at != listed.end()) offset[at->second] = turned.cast<float>();
      else if (turned.squaredNorm() > 0) index.push_back(i), offset.push_back(turned.cast<float>());
    }
  }

 private:
  struct Finger {
    const char* side = ".L";
    int number = 2;
    Eigen::Matrix3d together = Eigen::Matrix3d::Identity();
    Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  };
  static std::string name(int finger, int bone, const char* side, const char* end) {
    return "finger" + std::to_string(finger) + "-" + std::to_string(bone) + side + "____" + end;
  }
  // Each finger turned about its knuckle towards the middle finger, then its three bones bent
  // about their heads, each after the one before (the rotations fixed; the translations follow
  // the joints given).
  std::map<std::string, Rigid> transforms(const Joint& joint) const {
    std::map<std::string, Rigid> out;
    const auto about = [](const Eigen::Vector3d& centre, const Eigen::Matrix3d& r) {
      Rigid g;
      g.r = r;
      g.t = centre - r * centre;
      return g;
    };
    const auto compose = [](const Rigid& outer, const Rigid& inner) {  // outer after inner
      Rigid g;
      g.r = outer.r * inner.r;
      g.t = outer.r * inner.t + outer.t;
      return g;
    };
    for (const Finger& f : fingers_) {
      Rigid chain = about(joint(name(f.number, 1, f.side, "head")), f.together);
      for (int b = 1; b <= 3; ++b) {
        const Eigen::Vector3d head = chain.r * joint(name(f.number, b, f.side, "head")) + chain.t;
        chain = compose(about(head, Eigen::AngleAxisd(bend_.bend[b - 1] * M_PI / 180, f.axis).toRotationMatrix()), chain);
        out["finger" + std::to_string(f.number) + "-" + std::to_string(b) + f.side] = chain;
      }
    }
    return out;
  }
  // Linear blend of the bones' transforms by the rig's weights (the other bones stay: `still`
  // times the point is their part).
  Eigen::Vector3d blend(int i, const std::map<std::string, Rigid>& bones, const Eigen::Vector3d& x, double still = 1.0) const {
    if (influence_[i].empty() || !(total_[i] > 0)) return x;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double fingers = 0;
    for (const auto& [bone, w] : influence_[i]) {
      const Rigid& g = bones.at(bone);
      sum += w * (g.r * x + g.t);
      fingers += w;
    }
    return (sum + still * (total_[i] - fingers) * x) / total_[i];
  }
  Eigen::Matrix3d linear(int i) const {
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    double fingers = 0;
    for (const auto& [bone, w] : influence_[i]) sum += w * bones_.at(bone).r, fingers += w;
    return (sum + (total_[i] - fingers) * Eigen::Matrix3d::Identity()) / total_[i];
  }
  int skin_;
  FingerBend bend_;
  std::vector<Finger> fingers_;
  std::map<std::string, Rigid> bones_;
  std::map<std::string, std::vector<int>> helpers_;  // a rig joint's vertices
  std::vector<std::vector<std::pair<std::string, double>>> influence_;  // per skin vertex: its finger bones' weights
  std::vector<double> total_;  // per skin vertex: the sum of all its weights
};

struct Target {
  std::vector<int> index;
  std::vector<Eigen::Vector3f> offset;
};

Target readTarget(const std::string& path, const std::unordered_map<int, int>& keep) {
  const std::string text = readFile(path);
  Target t;
  forEachLine(text, [&](std::string_view line, int lineNo) {
    if (line.empty() || line[0] == '#') return;
    const auto f = splitWhitespace(line);
    if (f.empty()) return;
    double v[4];
    if (f.size() != 4) throw InputError(path, lineNo, "expected 'index dx dy dz'");
    for (int k = 0; k < 4; ++k)
      if (!parseFiniteDouble(f[k], v[k])) throw InputError(path, lineNo, "'" + std::string(f[k]) + "' is not a number");
    auto it = keep.find(static_cast<int>(v[0]));
    if (it == keep.end() || (v[1] == 0 && v[2] == 0 && v[3] == 0)) return;  // zero rows carry nothing
    t.index.push_back(it->second);
    t.offset.emplace_back(static_cast<float>(v[1] * kUnit), static_cast<float>(v[2] * kUnit), static_cast<float>(v[3] * kUnit));
  });
  return t;
}
}  // namespace

BodyModel importMakeHuman(const std::string& dir) {
  const Obj obj = readObj(dir + "/3dobjs/base.obj");
  const nlohmann::json skel = readJson(dir + "/rigs/default.mhskel");
  const nlohmann::json weights = readJson(dir + "/rigs/default_weights.mhw");

  // Skin vertices: those the body faces use (0..13379 in hm08).
  int skin = 0;
  for (const auto& f : obj.bodyFaces)
    for (int v : f.v) skin = std::max(skin, v + 1);
  if (skin > static_cast<int>(obj.v.size())) throw InputError(dir + "/3dobjs/base.obj", 0, "face index beyond the vertices");

  std::vector<Eigen::Vector3f> positions = obj.v;
  const RelaxedHands hands(obj.v, skin, skel, weights, dir);
  hands.pose(positions);

  BodyModel m;
  m.name = "makehuman-hm08";
  m.skinVertices = skin;
  std::unordered_map<int, int> modelIndex;  // base.obj vertex -> model vertex
  std::vector<int> sourceOf;
  for (int i = 0; i < skin; ++i) {
    modelIndex[i] = i;
    sourceOf.push_back(i);
  }
  // Joint anchors (mostly the joint-* cubes, outside the skin) become extra model vertices.
  const auto& joints = skel.at("joints");
  for (int j = 0; j < kBodyJoints; ++j) {
    std::vector<int> idx;
    for (const auto& name : kJointAnchors[j]) {
      if (!joints.contains(name)) throw InputError(dir + "/rigs/default.mhskel", 0, "no joint '" + name + "'");
      for (int v : joints.at(name)) {
        if (v < 0 || v >= static_cast<int>(obj.v.size())) throw InputError(dir + "/rigs/default.mhskel", 0, "joint vertex out of range");
        if (!modelIndex.count(v)) {
          modelIndex[v] = static_cast<int>(sourceOf.size());
          sourceOf.push_back(v);
        }
        idx.push_back(modelIndex[v]);
      }
    }
    for (int i : idx) m.jointRegressor[j].push_back({i, 1.0f / idx.size()});
    m.parents[j] = kSmplParents[j];
  }
  m.templateVertices.resize(static_cast<Eigen::Index>(sourceOf.size()), 3);
  for (std::size_t i = 0; i < sourceOf.size(); ++i) m.templateVertices.row(i) = positions[sourceOf[i]].transpose() * static_cast<float>(kUnit);

  // Triangles and the UV-split render mesh.
  std::map<std::pair<int, int>, int> split;
  for (const auto& f : obj.bodyFaces) {
    std::vector<int> s;
    for (std::size_t k = 0; k < f.v.size(); ++k) {
      if (f.vt[k] < 0 || f.vt[k] >= static_cast<int>(obj.vt.size())) throw InputError(dir + "/3dobjs/base.obj", 0, "UV index out of range");
      auto [it, inserted] = split.try_emplace({f.v[k], f.vt[k]}, static_cast<int>(m.uvs.size()));
      if (inserted) {
        m.uvs.push_back(obj.vt[f.vt[k]]);
        m.uvVertexSource.push_back(f.v[k]);
      }
      s.push_back(it->second);
    }
    for (std::size_t k = 1; k + 1 < f.v.size(); ++k) {
      m.triangles.emplace_back(f.v[0], f.v[k], f.v[k + 1]);
      m.uvTriangles.emplace_back(s[0], s[k], s[k + 1]);
    }
  }

  // Skinning: the rig's 163 bones pooled onto 24 joints, the 4 strongest kept, normalised.
  std::vector<std::array<double, kBodyJoints>> pooled(skin);
  for (auto& p : pooled) p.fill(0.0);
  for (const auto& [bone, list] : weights.at("weights").items()) {
    const int j = pooledJoint(bone);
    for (const auto& pair : list) {
      const int v = pair.at(0).get<int>();
      const float w = pair.at(1).get<float>();
      if (v >= 0 && v < skin && w >= 1e-4f) pooled[v][j] += w;
    }
  }
  m.skinWeights.resize(skin);
  m.parts.resize(skin);
  for (int v = 0; v < skin; ++v) {
    if (!strongestInfluences(pooled[v], m.skinWeights[v]))
      throw InputError(dir + "/rigs/default_weights.mhw", 0, "skin vertex " + std::to_string(v) + " has no weights");
    m.parts[v] = bodyPartOfJoint(m.skinWeights[v][0].joint);
  }

  // Shape: the macro targets, identical files merged, each weighted by its name's tokens.
  const std::string targetDir = dir + "/targets/macrodetails";
  std::vector<std::string> files;
  std::error_code ec;
  for (std::filesystem::recursive_directory_iterator it(targetDir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().extension() == ".target") files.push_back(it->path().string());
  if (ec || files.empty()) throw InputError(targetDir, 0, "no .target files");
  std::sort(files.begin(), files.end());
  std::map<std::size_t, int> byHash;
  std::unordered_map<int, int> everyVertex;
  for (int i = 0; i < static_cast<int>(obj.v.size()); ++i) everyVertex[i] = i;
  for (const auto& file : files) {
    // Every vertex's offset (the rig joints' among them), then the model's vertices' own.
    const Target all = readTarget(file, everyVertex);
    std::unordered_map<int, Eigen::Vector3f> moved;
    Target t;
    for (std::size_t k = 0; k < all.index.size(); ++k) {
      moved[all.index[k]] = all.offset[k];
      const auto model = modelIndex.find(all.index[k]);
      if (model != modelIndex.end()) t.index.push_back(model->second), t.offset.push_back(all.offset[k]);
    }
    hands.turnOffsets(t.index, t.offset, [&](int i) {
      const auto it = moved.find(i);
      return it == moved.end() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(it->second.cast<double>());
    });
    std::string stem = std::filesystem::path(file).stem().string();
    std::vector<std::string> tokens;
    std::stringstream ss(stem);
    for (std::string tok; std::getline(ss, tok, '-');) tokens.push_back(tok);
    if (t.index.empty()) continue;
    std::size_t h = t.index.size();
    for (std::size_t i = 0; i < t.index.size(); ++i)
      h = h * 1000003u ^ std::hash<float>()(t.offset[i].x()) ^ (std::hash<float>()(t.offset[i].y()) << 1) ^
          (std::hash<float>()(t.offset[i].z()) << 2) ^ static_cast<std::size_t>(t.index[i]);
    auto found = byHash.find(h);
    if (found != byHash.end() && m.shapeDirections[found->second].vertex == t.index &&
        m.shapeDirections[found->second].offset == t.offset) {
      m.shapeDirections[found->second].factorSets.push_back(tokens);
      continue;
    }
    ShapeDirection d;
    d.vertex = std::move(t.index);
    d.offset = std::move(t.offset);
    d.factorSets.push_back(tokens);
    byHash[h] = static_cast<int>(m.shapeDirections.size());
    m.shapeDirections.push_back(std::move(d));
  }
  m.shapeParameters = {
      {"gender", 0, 1, 0.5, "0 female .. 1 male"},
      {"age", 0, 1, 0.5, "0 = 1 year, 0.1875 = 11, 0.5 = 25, 1 = 90 years"},
      {"muscle", 0, 1, 0.5, "0 least .. 1 most muscular"},
      {"weight", 0, 1, 0.5, "0 thinnest .. 1 heaviest"},
      {"height", 0, 1, 0.5, "0 shortest .. 1 tallest"},
      {"proportions", 0, 1, 0.5, "0 uncommon .. 1 ideal body proportions"},
      {"african", 0, 1, 1.0 / 3, "ethnic mix weight (the three are normalised to sum to 1)"},
      {"asian", 0, 1, 1.0 / 3, "ethnic mix weight"},
      {"caucasian", 0, 1, 1.0 / 3, "ethnic mix weight"},
  };
  validateBodyModel(m, dir);
  return m;
}

}  // namespace at
