// Named joint layouts (DESIGN.md "Conventions"): names, order, parents of a kinematic tree, and
// the landmark each joint stands for. Layouts are static tables; a Skeleton points at one.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "skeleton/landmark.h"

namespace at {

struct JointLayout {
  std::string name;
  std::vector<std::string> joints;
  std::vector<int> parents;          // -1 for the root
  std::vector<Landmark> landmarks;   // what each joint is, anatomically

  int size() const { return static_cast<int>(joints.size()); }
  int root() const;
  // Index of a joint by name, or -1.
  int indexOf(std::string_view joint) const;
  // Index of the first joint standing for a landmark, or -1.
  int indexOf(Landmark l) const;
  // Children of each joint, in joint order.
  std::vector<std::vector<int>> children() const;
};

// The layout with this name (smpl-24, h36m-17, coco-17, body-25, blazepose-33, cmu-31).
// Throws std::invalid_argument naming the known layouts when there is none.
const JointLayout& jointLayout(std::string_view name);
const JointLayout* findJointLayout(std::string_view name);
// All layouts, canonical one (smpl-24) first.
const std::vector<const JointLayout*>& allJointLayouts();
// "smpl-24, h36m-17, ..." for messages and help texts.
std::string jointLayoutNames();

}  // namespace at
