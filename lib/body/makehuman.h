// Builds the default BodyModel from the CC0 MakeHuman assets (notes/makehuman.md): the `body`
// group of base.obj, the macro targets with MakeHuman's weighting as named shape parameters, and
// the 163-bone default rig pooled onto the smpl-24 joints.
#pragma once

#include <string>

#include "body/body_model.h"

namespace at {

// `makehumanData` is MakeHuman's data folder (the one holding 3dobjs/, targets/, rigs/).
// Throws InputError naming the file that is missing or malformed.
BodyModel importMakeHuman(const std::string& makehumanData);

}  // namespace at
