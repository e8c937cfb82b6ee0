#include "skeleton/bones.h"

#include <sstream>
#include <stdexcept>

#include "common/text.h"

namespace at {

double BoneLengths::legLength() const {
  double sum = 0;
  int sides = 0;
  for (auto [knee, ankle] : {std::pair{Landmark::LKnee, Landmark::LAnkle}, std::pair{Landmark::RKnee, Landmark::RAnkle}}) {
    const int k = layout->indexOf(knee), a = layout->indexOf(ankle);
    if (k < 0 || a < 0 || layout->parents[a] != k) continue;
    const int h = layout->parents[k];
    if (h < 0 || !known[k] || !known[a]) continue;
    sum += length[k] + length[a];
    ++sides;
  }
  return sides ? sum / sides : 0.0;
}

BoneLengths measureBoneLengths(const Skeleton& s) {
  BoneLengths b{s.layout, std::vector<double>(s.size(), 0.0), std::vector<bool>(s.size(), false)};
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.layout->parents[j];
    if (p < 0) continue;
    if (s.valid(j) && s.valid(p)) {
      b.length[j] = (s.position[j] - s.position[p]).norm();
      b.known[j] = true;
    }
  }
  return b;
}

BoneDirections measureBoneDirections(const Skeleton& s) {
  BoneDirections d{std::vector<Eigen::Vector3d>(s.size(), Eigen::Vector3d::Zero()), std::vector<bool>(s.size(), false)};
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.layout->parents[j];
    if (p < 0 || !s.valid(j) || !s.valid(p)) continue;
    const Eigen::Vector3d v = s.position[j] - s.position[p];
    const double n = v.norm();
    if (n < 1e-9) continue;  // a zero-length bone has no direction
    d.direction[j] = v / n;
    d.known[j] = true;
  }
  return d;
}

BoneLengths parseBoneLengths(const std::string& text, const JointLayout& layout) {
  BoneLengths b{&layout, std::vector<double>(layout.size(), 0.0), std::vector<bool>(layout.size(), false)};
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    while (!item.empty() && item.front() == ' ') item.erase(0, 1);
    while (!item.empty() && item.back() == ' ') item.pop_back();
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("bone length '" + item + "' is not JOINT=METRES");
    const std::string name = item.substr(0, eq);
    const int j = layout.indexOf(name);
    if (j < 0) throw std::invalid_argument("unknown joint '" + name + "' in bone lengths (layout " + layout.name + ")");
    if (layout.parents[j] < 0) throw std::invalid_argument("'" + name + "' is the root: it has no bone");
    double v;
    if (!parseFiniteDouble(item.substr(eq + 1), v) || v < 0 || v > 5)
      throw std::invalid_argument("bone length of '" + name + "' must be between 0 and 5 metres");
    b.length[j] = v;
    b.known[j] = true;
  }
  return b;
}

std::vector<Eigen::Vector3d> rebuildFromRoot(const JointLayout& layout, int rootJoint, const Eigen::Vector3d& rootPosition,
                                             const std::vector<Eigen::Vector3d>& directions,
                                             const std::vector<double>& lengths) {
  const int n = layout.size();
  std::vector<Eigen::Vector3d> p(n, Eigen::Vector3d::Zero());
  std::vector<bool> done(n, false);
  const auto children = layout.children();
  std::vector<int> queue = {rootJoint};
  p[rootJoint] = rootPosition;
  done[rootJoint] = true;
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const int u = queue[q];
    for (int c : children[u])
      if (!done[c]) {
        p[c] = p[u] + lengths[c] * directions[c];  // eq. 4
        done[c] = true;
        queue.push_back(c);
      }
    const int parent = layout.parents[u];
    if (parent >= 0 && !done[parent]) {
      p[parent] = p[u] - lengths[u] * directions[u];  // the same bone, walked towards the root
      done[parent] = true;
      queue.push_back(parent);
    }
  }
  return p;
}

}  // namespace at
