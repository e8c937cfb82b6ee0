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

// The converted pose models: $ACTIONTRANSFER_POSE_MODELS (meson test sets it to the build's).
inline std::string testPoseModelDir() {
  const char* d = std::getenv("ACTIONTRANSFER_POSE_MODELS");
  return d ? d : "tools/models";
}

// Skips a test when setup could not fetch the pose models.
#define NEED_POSE_MODELS()                                                                                     \
  if (!fileExists(testPoseModelDir() + "/blazepose-full.pb") || !fileExists(testPoseModelDir() + "/blazepose-detector.pb")) \
  GTEST_SKIP() << "no converted pose models in " << testPoseModelDir() << " (scripts/setup fetches them)"
