// Loads an SMPL model file (.npz: v_template, shapedirs, posedirs, J_regressor, weights,
// kintree_table, f) into the same BodyModel, for users who hold an SMPL licence. Shape
// parameters are beta0..betaK-1 (linear, -3..3); pose blend shapes are used when present.
#pragma once

#include <string>

#include "body/body_model.h"

namespace at {

BodyModel loadSmplNpz(const std::string& path);

}  // namespace at
