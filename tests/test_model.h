// The body model the tests use: $ACTIONTRANSFER_MODEL (meson test sets it to the built one).
#pragma once

#include <cstdlib>
#include <string>

#include "body/model_file.h"
#include "test_data.h"

inline std::string testModelPath() {
  const char* path = std::getenv("ACTIONTRANSFER_MODEL");
  return path ? path : "tools/makehuman.atbm";
}

inline const at::BodyModel& testModel() {
  static const at::BodyModel m = at::loadBodyModel(testModelPath());
  return m;
}

// Skips a test when the build had no MakeHuman assets to make the model from.
#define NEED_MODEL() \
  if (!fileExists(testModelPath())) GTEST_SKIP() << "no body model (MakeHuman assets missing at build time)"
