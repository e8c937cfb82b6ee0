// The compact body-model file (".atbm"): the whole BodyModel in one little-endian binary blob,
// written once by `actiontransfer model build` and loaded in milliseconds.
#pragma once

#include <istream>
#include <string>

#include "body/body_model.h"

namespace at {

void saveBodyModel(const BodyModel& m, const std::string& path);
// Throws InputError naming the file for a missing, truncated or corrupt file.
BodyModel loadBodyModel(const std::string& path);
// The same from a stream of `size` bytes; `source` names it in errors.
BodyModel loadBodyModel(std::istream& in, std::size_t size, const std::string& source);
// A model file of either kind: an SMPL .npz by its extension, otherwise our .atbm.
BodyModel loadAnyBodyModel(const std::string& path);

}  // namespace at
