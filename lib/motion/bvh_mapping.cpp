#include "motion/bvh_mapping.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <optional>

#include "common/error.h"

namespace at {

namespace {
using L = Landmark;

enum class Side { None, Left, Right };

struct Parsed {
  Side side = Side::None;
  std::string part;  // lower case letters only
};

std::string lettersLower(std::string_view s) {
  std::string out;
  for (char c : s)
    if (std::isalpha(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool iequalsPrefix(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (std::size_t i = 0; i < prefix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[i])) != prefix[i]) return false;
  return true;
}

Parsed parseName(std::string_view name) {
  if (auto colon = name.rfind(':'); colon != std::string_view::npos) name.remove_prefix(colon + 1);
  Parsed p;
  std::string_view rest = name;
  auto suffixSide = [&](std::string_view s, Side& side) {
    // "foot.L", "foot_l", "Foot_Left", "foot.R"
    const std::string lower = [&] { std::string t(s); for (auto& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c))); return t; }();
    for (std::string_view suf : {".l", "_l", " l", ".left", "_left"})
      if (lower.size() > suf.size() && lower.compare(lower.size() - suf.size(), suf.size(), suf) == 0) {
        side = Side::Left;
        return s.substr(0, s.size() - suf.size());
      }
    for (std::string_view suf : {".r", "_r", " r", ".right", "_right"})
      if (lower.size() > suf.size() && lower.compare(lower.size() - suf.size(), suf.size(), suf) == 0) {
        side = Side::Right;
        return s.substr(0, s.size() - suf.size());
      }
    return s;
  };
  if (iequalsPrefix(rest, "left")) {
    p.side = Side::Left;
    rest.remove_prefix(4);
  } else if (iequalsPrefix(rest, "right")) {
    p.side = Side::Right;
    rest.remove_prefix(5);
  } else {
    rest = suffixSide(rest, p.side);
    // "LHipJoint", "lShldr", "RThumb": a single l/r followed by a capital letter.
    if (p.side == Side::None && rest.size() > 1 && std::isupper(static_cast<unsigned char>(rest[1])) &&
        (rest[0] == 'l' || rest[0] == 'L' || rest[0] == 'r' || rest[0] == 'R')) {
      p.side = (rest[0] == 'l' || rest[0] == 'L') ? Side::Left : Side::Right;
      rest.remove_prefix(1);
    }
  }
  p.part = lettersLower(rest);
  return p;
}

struct Joint {
  int index;
  Parsed parsed;
  int depth;
  bool zeroOffset;
};

class Finder {
 public:
  Finder(const BvhHierarchy& h) : h_(h) {
    double scale = 0;
    for (const auto& j : h.joints) scale = std::max(scale, j.offset.norm());
    const double eps = std::max(1e-9, scale * 1e-6);
    for (int i = 0; i < static_cast<int>(h.joints.size()); ++i) {
      const auto& j = h.joints[i];
      const int depth = j.parent < 0 ? 0 : joints_[j.parent].depth + 1;
      joints_.push_back({i, parseName(j.name), depth, j.parent >= 0 && j.offset.norm() < eps});
    }
    children_.resize(h.joints.size());
    for (int i = 0; i < static_cast<int>(h.joints.size()); ++i)
      if (h.joints[i].parent >= 0) children_[h.joints[i].parent].push_back(i);
  }

  // Shallowest joint (not an End Site) on `side` whose part is the first word of `words` found,
  // optionally restricted to descendants of `under` and skipping joints that sit on their parent.
  int find(Side side, std::initializer_list<std::string_view> words, int under = -1, bool skipZero = true) const {
    for (std::string_view w : words) {
      int best = -1;
      for (const Joint& j : joints_) {
        if (h_.joints[j.index].endSite || j.parsed.side != side || j.parsed.part != w) continue;
        if (skipZero && j.zeroOffset) continue;
        if (under >= 0 && !isDescendant(j.index, under)) continue;
        if (best < 0 || j.depth < joints_[best].depth) best = j.index;
      }
      if (best >= 0) return best;
    }
    return -1;
  }

  // Like find(), but all words rank equally: the shallowest joint with any of them.
  int findShallowest(Side side, std::initializer_list<std::string_view> words, bool skipZero) const {
    int best = -1;
    for (std::string_view w : words) {
      const int j = find(side, {w}, -1, skipZero);
      if (j >= 0 && (best < 0 || joints_[j].depth < joints_[best].depth)) best = j;
    }
    return best;
  }

  bool isDescendant(int j, int ancestor) const {
    for (int p = h_.joints[j].parent; p >= 0; p = h_.joints[p].parent)
      if (p == ancestor) return true;
    return false;
  }

  // First child chain below `j` that moves away from it: the joint (or End Site) that ends j's bone.
  int boneEnd(int j, bool allowEndSite, std::initializer_list<std::string_view> avoid = {}) const {
    std::vector<int> queue = {j};
    for (std::size_t q = 0; q < queue.size(); ++q) {
      for (int c : children_[queue[q]]) {
        bool skip = false;
        for (auto a : avoid)
          if (joints_[c].parsed.part.find(a) != std::string::npos) skip = true;
        if (skip) continue;
        if (!joints_[c].zeroOffset && (allowEndSite || !h_.joints[c].endSite)) return c;
        queue.push_back(c);
      }
    }
    return -1;
  }

  const Joint& joint(int i) const { return joints_[i]; }

 private:
  const BvhHierarchy& h_;
  std::vector<Joint> joints_;
  std::vector<std::vector<int>> children_;
};

std::string lowerCopy(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

BvhLandmarkMapping BvhLandmarkMapping::build(const BvhHierarchy& h, const std::string& source) {
  BvhLandmarkMapping m;

  // Our own export (and files that use a layout's names exactly) map one to one.
  for (const JointLayout* layout : allJointLayouts()) {
    std::vector<int> idx;
    for (const auto& name : layout->joints) {
      int found = -1;
      for (int i = 0; i < static_cast<int>(h.joints.size()); ++i) {
        std::string bvhName = h.joints[i].name;
        std::string want = name;
        for (auto& c : want)
          if (c == ' ' || c == '/' || c == '{' || c == '}') c = '_';
        if (!h.joints[i].endSite && lowerCopy(bvhName) == lowerCopy(want)) found = i;
      }
      if (found < 0) break;
      idx.push_back(found);
    }
    if (static_cast<int>(idx.size()) == layout->size()) {
      m.exactLayout_ = layout;
      m.exactJoints_ = idx;
      // A joint that sits on its parent (a rotation-only helper) says nothing about its landmark.
      double scale = 0;
      for (const auto& j : h.joints) scale = std::max(scale, j.offset.norm());
      for (int j = 0; j < layout->size(); ++j) {
        const BvhJoint& bj = h.joints[idx[j]];
        if (bj.parent >= 0 && bj.offset.norm() < std::max(1e-9, scale * 1e-6)) continue;
        bool dup = false;
        for (const auto& s : m.sources_) dup |= s.first == layout->landmarks[j];
        if (!dup) m.sources_.push_back({layout->landmarks[j], {{idx[j]}, 0.0}});
      }
      return m;
    }
  }

  Finder f(h);
  auto add = [&](Landmark l, int joint) {
    if (joint >= 0) m.sources_.push_back({l, {{joint}, 0.0}});
  };

  for (Side side : {Side::Left, Side::Right}) {
    const bool left = side == Side::Left;
    const int hip = f.find(side, {"upleg", "upperleg", "thigh", "hip", "femur"});
    const int knee = f.find(side, {"leg", "lowerleg", "shin", "knee", "calf", "tibia"}, hip);
    const int ankle = f.find(side, {"foot", "ankle"}, knee);
    if (hip < 0 || knee < 0 || ankle < 0)
      throw InputError(source, 0, std::string("cannot find the ") + (left ? "left" : "right") +
                                      " leg (hip, knee, ankle) among the BVH joint names");
    add(left ? L::LHip : L::RHip, hip);
    add(left ? L::LKnee : L::RKnee, knee);
    add(left ? L::LAnkle : L::RAnkle, ankle);
    const int ball = f.find(side, {"toebase", "toe", "toes", "ball"}, ankle);
    if (ball >= 0) {
      add(left ? L::LFoot : L::RFoot, ball);
      add(left ? L::LBigToe : L::RBigToe, f.boneEnd(ball, true));
    } else {
      add(left ? L::LBigToe : L::RBigToe, f.boneEnd(ankle, true));
    }
    const int heel = f.find(side, {"heel"}, ankle);
    add(left ? L::LHeel : L::RHeel, heel);

    const int elbow = f.find(side, {"forearm", "lowerarm", "elbow"});
    if (elbow >= 0) {
      int shoulder = -1;
      for (std::string_view w : {"upperarm", "arm", "shldr", "shoulder", "humerus"}) {
        shoulder = f.find(side, {w});
        if (shoulder >= 0 && f.isDescendant(elbow, shoulder)) break;
        shoulder = -1;
      }
      const int wrist = f.find(side, {"wrist", "hand"}, elbow);
      add(left ? L::LShoulder : L::RShoulder, shoulder);
      add(left ? L::LElbow : L::RElbow, elbow);
      add(left ? L::LWrist : L::RWrist, wrist);
      int collar = f.find(side, {"collar", "clavicle"});
      if (collar < 0 && shoulder >= 0) {
        // A side joint above the shoulder (MotionBuilder's "LeftShoulder") is the collar.
        const int p = h.joints[shoulder].parent;
        if (p >= 0 && f.joint(p).parsed.side == side && !f.joint(p).zeroOffset) collar = p;
      }
      if (collar >= 0 && shoulder >= 0 && f.isDescendant(shoulder, collar)) add(left ? L::LCollar : L::RCollar, collar);
      if (wrist >= 0) {
        add(left ? L::LHand : L::RHand, f.boneEnd(wrist, false, {"thumb"}));
        int thumb = -1;
        for (int i = 0; i < static_cast<int>(h.joints.size()) && thumb < 0; ++i)
          if (f.joint(i).parsed.part.find("thumb") != std::string::npos && f.isDescendant(i, wrist)) thumb = i;
        if (thumb >= 0) add(left ? L::LThumb : L::RThumb, f.joint(thumb).zeroOffset ? f.boneEnd(thumb, true) : thumb);
      }
    }
    add(left ? L::LEye : L::REye, f.find(side, {"eye"}));
    add(left ? L::LEar : L::REar, f.find(side, {"ear"}));
  }

  // Pelvis: a joint called hips/pelvis, else the root.
  int pelvis = f.find(Side::None, {"hips", "pelvis", "hip"}, -1, false);
  if (pelvis < 0) pelvis = 0;
  add(L::Pelvis, pelvis);
  const int neck = f.findShallowest(Side::None, {"neck", "lowerneck", "necklower"}, false);
  const int head = f.find(Side::None, {"head"}, -1, false);
  if (neck >= 0) {
    add(L::Neck, neck);
    // The spine: the path pelvis -> neck, sampled where SMPL has spine1/2/3.
    std::vector<int> path;
    for (int j = neck; j >= 0 && j != pelvis; j = h.joints[j].parent) path.push_back(j);
    path.push_back(pelvis);
    std::reverse(path.begin(), path.end());
    if (path.front() == pelvis && f.isDescendant(neck, pelvis)) {
      m.sources_.push_back({L::SpineLow, {path, 0.22}});
      m.sources_.push_back({L::SpineMid, {path, 0.49}});
      m.sources_.push_back({L::SpineHigh, {path, 0.59}});
    }
  }
  if (head >= 0) {
    add(L::Head, head);
    const int top = f.find(Side::None, {"headtop", "headend", "headtopend", "top"}, head, false);
    if (top >= 0) {
      add(L::HeadTop, top);
    } else {
      for (int i = 0; i < static_cast<int>(h.joints.size()); ++i)
        if (h.joints[i].endSite && h.joints[i].parent == head) add(L::HeadTop, i);
    }
  }
  add(L::Nose, f.find(Side::None, {"nose"}, -1, false));
  return m;
}

Skeleton BvhLandmarkMapping::exactSkeleton(const std::vector<Eigen::Vector3d>& positions, double metresPerUnit) const {
  Skeleton s(*exactLayout_);
  for (int j = 0; j < exactLayout_->size(); ++j) {
    s.position[j] = positions[exactJoints_[j]] * metresPerUnit;
    s.confidence[j] = 1.0;
  }
  return s;
}

LandmarkSet BvhLandmarkMapping::landmarks(const std::vector<Eigen::Vector3d>& positions, double metresPerUnit) const {
  LandmarkSet set;
  for (const auto& [landmark, src] : sources_) {
    if (set.has(landmark)) continue;
    Eigen::Vector3d p;
    if (src.path.size() == 1) {
      p = positions[src.path[0]];
    } else {
      double total = 0;
      for (std::size_t k = 1; k < src.path.size(); ++k) total += (positions[src.path[k]] - positions[src.path[k - 1]]).norm();
      double want = src.fraction * total;
      p = positions[src.path.back()];
      for (std::size_t k = 1; k < src.path.size(); ++k) {
        const Eigen::Vector3d a = positions[src.path[k - 1]], b = positions[src.path[k]];
        const double len = (b - a).norm();
        if (want <= len || k + 1 == src.path.size()) {
          p = len > 0 ? a + (b - a) * std::min(1.0, want / len) : a;
          break;
        }
        want -= len;
      }
    }
    set.set(landmark, p * metresPerUnit, 1.0);
  }
  return set;
}

std::string BvhLandmarkMapping::describe(const BvhHierarchy& h) const {
  std::string s = exactLayout_ ? "names of layout " + exactLayout_->name + "; " : "";
  for (const auto& [landmark, src] : sources_) {
    s += std::string(landmarkName(landmark)) + "<-";
    if (src.path.size() > 1) {
      char frac[16];
      std::snprintf(frac, sizeof frac, "%.2f", src.fraction);
      s += h.joints[src.path.front()].name + ".." + h.joints[src.path.back()].name + "@" + frac;
    } else {
      s += h.joints[src.path.back()].name;
    }
    s += " ";
  }
  return s;
}

}  // namespace at
