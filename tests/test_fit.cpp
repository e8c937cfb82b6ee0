// Skeleton -> pose fitting on real motion capture, retargeted to the model's own bones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "body/model_file.h"
#include "fit/pose_fitter.h"
#include "motion/motion_stream.h"
#include "skeleton/retarget.h"
#include "test_data.h"

using namespace at;

namespace {
const BodyModel* model() {
  static std::unique_ptr<BodyModel> m;
  if (!m) {
    const char* path = std::getenv("ACTIONTRANSFER_MODEL");
    if (!fileExists(path ? path : "tools/makehuman.atbm")) return nullptr;
    m = std::make_unique<BodyModel>(loadBodyModel(path ? path : "tools/makehuman.atbm"));
  }
  return m.get();
}

// The clip in smpl-24, on the model's bones (feet locked, so bone lengths stay exact).
std::vector<Skeleton> onModelBones(const std::string& clip, const PoseFitter& fitter) {
  const SkeletonSequence seq = readMotionFile(dataDir() + "/mocap/cmu/" + clip);
  RetargetOptions o;
  o.targetBranches = true;
  Retargeter r(fitter.restSkeleton(), o);
  std::vector<Skeleton> out;
  for (const auto& f : seq.frames) out.push_back(r.process(f, 1.0 / seq.fps));
  return out;
}

double mpjpe(const JointPositions& a, const Skeleton& b) {
  double sum = 0;
  for (int j = 0; j < kBodyJoints; ++j) sum += (a[j] - b.position[j]).norm();
  return sum / kBodyJoints;
}
}  // namespace

TEST(PoseFit, CmuWalkAndHopFitWithinCentimetres) {
  if (!model()) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  for (const char* clip : {"131_01.bvh", "131_03.bvh"}) {
    SCOPED_TRACE(clip);
    PoseFitter fitter(*model(), model()->defaultShape());
    const auto frames = onModelBones(clip, fitter);
    std::vector<double> errors;
    for (const auto& f : frames) errors.push_back(mpjpe(fitter.fit(f).joints, f));
    std::vector<double> sorted = errors;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2], worst = sorted.back();
    std::printf("%s: MPJPE median %.1f mm, worst %.1f mm\n", clip, 1e3 * median, 1e3 * worst);
    EXPECT_LT(median, 0.015);
    EXPECT_LT(worst, 0.040);
  }
}
