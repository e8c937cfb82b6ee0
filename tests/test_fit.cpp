// Skeleton -> pose fitting on real motion capture, retargeted to the model's own bones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "body/model_file.h"
#include "fit/pose_fitter.h"
#include "fit/pose_prior.h"
#include "fit/view_fit.h"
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

TEST(PoseFit, ThePelvisAndAPlantedFootStayWhereTheSkeletonHasThemWhenTheModelCannotFollowEveryJoint) {
  // A video's skeleton asks for what no body does (BlazePose's hands beyond the arm's reach, a
  // torso the model's spine cannot bend to): the fit misses somewhere. Missed at the pelvis and
  // the standing foot, that is a pop and a slide in the output, which the skeleton did not have.
  if (!model()) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.04);
  double missed[2][3] = {{0, 0, 0}, {0, 0, 0}};  // plain, anchored: pelvis, planted ankle, wrists
  for (int anchored = 0; anchored < 2; ++anchored) {
    PoseFitOptions o;
    o.anchorWeight = anchored ? 10.0 : 1.0;
    PoseFitter fitter(*model(), model()->defaultShape(), o);
    const auto frames = onModelBones("131_01.bvh", fitter);
    rng.seed(3);
    int n = 0;
    for (std::size_t i = 0; i < frames.size() && i < 200; ++i) {
      Skeleton s = frames[i];
      // The hands, the head and the collars off by 4 cm each, as no arm and spine reach.
      for (int j : {12, 13, 14, 15, 20, 21, 22, 23}) s.position[j] += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      const FootContacts planted{{true, false}};  // the left foot said standing
      const PoseFit f = fitter.fit(s, nullptr, &planted);
      missed[anchored][0] += (f.joints[0] - s.position[0]).norm();
      missed[anchored][1] += (f.joints[7] - s.position[7]).norm() + (f.joints[10] - s.position[10]).norm();
      missed[anchored][2] += (f.joints[20] - s.position[20]).norm() + (f.joints[21] - s.position[21]).norm();
      ++n;
    }
    for (double& m : missed[anchored]) m /= n;
  }
  std::printf("pelvis missed by %.1f -> %.1f mm, the planted ankle and foot by %.1f -> %.1f mm, the wrists by %.1f -> %.1f mm\n",
              1e3 * missed[0][0], 1e3 * missed[1][0], 1e3 * missed[0][1], 1e3 * missed[1][1], 1e3 * missed[0][2], 1e3 * missed[1][2]);
  EXPECT_LT(missed[1][0], 0.5 * missed[0][0]) << "the pelvis is anchored";
  EXPECT_LT(missed[1][1], 0.5 * missed[0][1]) << "the planted foot is anchored";
  EXPECT_LT(missed[1][0], 0.004);
  EXPECT_LT(missed[1][1], 0.008);
  // The miss goes to the limbs instead, which the noise put out of reach.
  EXPECT_GE(missed[1][2], missed[0][2]);
}

TEST(PoseFit, NoisyJointsComeOutCloserToTheTruth) {
  if (!model()) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  PoseFitter fitter(*model(), model()->defaultShape());
  const auto clean = onModelBones("131_01.bvh", fitter);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.02);  // 2 cm per coordinate
  double noisyError = 0, fittedError = 0;
  for (const auto& f : clean) {
    Skeleton noisy = f;
    for (auto& p : noisy.position) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const PoseFit fit = fitter.fit(noisy);
    double n = 0, g = 0;
    for (int j = 0; j < kBodyJoints; ++j) {
      n += (noisy.position[j] - f.position[j]).norm();
      g += (fit.joints[j] - f.position[j]).norm();
    }
    noisyError += n / kBodyJoints;
    fittedError += g / kBodyJoints;
  }
  std::printf("2 cm noise: input %.1f mm from the clean skeleton, fit %.1f mm\n", 1e3 * noisyError / clean.size(),
              1e3 * fittedError / clean.size());
  EXPECT_LT(fittedError, 0.8 * noisyError);
}

// The temporal term: smoother than independent per-frame fits (lower acceleration error against
// the clean motion), and no frame where a joint's rotation flips.
TEST(PoseFit, TemporalTermLowersAccelerationErrorAndNothingFlips) {
  if (!model()) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  // Every joint shakes alike here, the pelvis too: it is weighed as any joint (anchoring it, the
  // default for skeletons whose path has been steadied, would pass its shake to the whole body).
  PoseFitOptions temporal, perFrame;
  temporal.anchorWeight = perFrame.anchorWeight = 1.0;
  perFrame.temporalWeight = 0.0;
  PoseFitter smooth(*model(), model()->defaultShape(), temporal), independent(*model(), model()->defaultShape(), perFrame);
  const auto clean = onModelBones("131_01.bvh", smooth);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<PoseFit> a, b;
  for (const auto& f : clean) {
    Skeleton noisy = f;
    for (auto& p : noisy.position) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    a.push_back(smooth.fit(noisy));
    b.push_back(independent.fit(noisy));
  }
  auto accelerationError = [&](const std::vector<PoseFit>& fits) {
    double e = 0;
    for (std::size_t k = 1; k + 1 < fits.size(); ++k)
      for (int j = 0; j < kBodyJoints; ++j) {
        const Eigen::Vector3d got = fits[k + 1].joints[j] - 2 * fits[k].joints[j] + fits[k - 1].joints[j];
        const Eigen::Vector3d want = clean[k + 1].position[j] - 2 * clean[k].position[j] + clean[k - 1].position[j];
        e += (got - want).norm();
      }
    return e / ((fits.size() - 2) * kBodyJoints);
  };
  const double withTerm = accelerationError(a), without = accelerationError(b);
  std::printf("acceleration error: temporal %.2f mm/frame^2, per-frame %.2f mm/frame^2\n", 1e3 * withTerm, 1e3 * without);
  EXPECT_LT(withTerm, 0.7 * without);
  // No flips: at 120 fps no joint's local rotation jumps by more than 20 degrees between frames.
  for (std::size_t k = 1; k < a.size(); ++k)
    for (int j = 0; j < kBodyJoints; ++j) {
      const Eigen::AngleAxisd r0(a[k - 1].pose[j].norm(), a[k - 1].pose[j].norm() > 0 ? a[k - 1].pose[j].normalized() : Eigen::Vector3d::UnitX());
      const Eigen::AngleAxisd r1(a[k].pose[j].norm(), a[k].pose[j].norm() > 0 ? a[k].pose[j].normalized() : Eigen::Vector3d::UnitX());
      const double jump = Eigen::AngleAxisd(r0.toRotationMatrix().transpose() * r1.toRotationMatrix()).angle();
      ASSERT_LT(jump, 20.0 * M_PI / 180) << "frame " << k << " joint " << j;
    }
}

TEST(PoseFit, LearnedPriorPrefersHumanPosesAndKeepsTheFitTight) {
  if (!model()) GTEST_SKIP() << "no body model";
  const char* path = std::getenv("ACTIONTRANSFER_PRIOR");
  if (!path || !fileExists(path)) GTEST_SKIP() << "no pose prior built";
  AT_DATA_FILE(walk, "mocap/cmu/131_03.bvh");
  const PosePrior prior = loadPosePrior(path);
  ASSERT_EQ(prior.weights.size(), 8u);
  PoseFitOptions o;
  o.prior = &prior;
  PoseFitter fitter(*model(), model()->defaultShape(), o);
  const auto frames = onModelBones("131_03.bvh", fitter);
  std::vector<double> errors;
  Eigen::VectorXd natural(PosePrior::kDims);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const PoseFit fit = fitter.fit(frames[k]);
    errors.push_back(mpjpe(fit.joints, frames[k]));
    if (k == 500)
      for (int j = 1; j < kBodyJoints; ++j) natural.segment<3>(3 * (j - 1)) = fit.pose[j];
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.015);
  // A fitted hop pose costs far less under the prior than the same joints twisted at random.
  std::mt19937 rng(1);
  std::normal_distribution<double> twist(0.0, 0.8);
  Eigen::VectorXd contorted = natural;
  for (int i = 0; i < PosePrior::kDims; ++i) contorted[i] += twist(rng);
  auto cost = [&](const Eigen::VectorXd& b) { return prior.residual(b, prior.bestComponent(b)).squaredNorm(); };
  EXPECT_LT(cost(natural) * 10, cost(contorted));
  // Save and load give the same prior.
  const std::string copy = writeTemp("prior.json", "");
  savePosePrior(prior, copy);
  EXPECT_NEAR(cost(natural), [&] { const PosePrior p = loadPosePrior(copy); return p.residual(natural, p.bestComponent(natural)).squaredNorm(); }(), 1e-6);
}

// The paper's 17-joint skeleton as input: the joints it has are matched, the rest follow.
TEST(PoseFit, H36mSkeletonsFitOnTheirOwnJoints) {
  if (!model()) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  PoseFitter fitter(*model(), model()->defaultShape());
  const auto frames = onModelBones("131_01.bvh", fitter);
  const JointLayout& h36m = jointLayout("h36m-17");
  const JointLayout& smpl = jointLayout("smpl-24");
  std::vector<double> errors;
  for (std::size_t k = 0; k < frames.size(); k += 2) {
    const PoseFit fit = fitter.fit(convertLayout(frames[k], h36m));
    double sum = 0;
    int n = 0;
    for (int j = 0; j < kBodyJoints; ++j)
      if (h36m.indexOf(smpl.landmarks[j]) >= 0) {
        sum += (fit.joints[j] - frames[k].position[j]).norm();
        ++n;
      }
    errors.push_back(sum / n);
  }
  std::sort(errors.begin(), errors.end());
  std::printf("h36m-17 input: MPJPE on its joints median %.1f mm\n", 1e3 * errors[errors.size() / 2]);
  EXPECT_LT(errors[errors.size() / 2], 0.015);
}

// Eq. 10: image-space joints of the same frame pull the fit towards what the camera saw.
TEST(PoseFit, ImageJointsCorrectNoisyDepthFreeErrors) {
  if (!model()) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  PoseFitter with(*model(), model()->defaultShape()), without(*model(), model()->defaultShape());
  const auto clean = onModelBones("131_01.bvh", with);
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.03);
  double err3dWith = 0, err3dWithout = 0, pixWith = 0, pixWithout = 0;
  int n = 0;
  for (std::size_t k = 300; k < 400; ++k) {
    const Skeleton& truth = clean[k];
    ImageJoints image;
    image.K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
    image.R = Eigen::Vector3d(1, -1, -1).asDiagonal();  // looking along -Z, y down
    const Eigen::Vector3d center = truth.position[0] + Eigen::Vector3d(0, 0, 3.5);
    image.t = -image.R * center;
    auto project = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = image.K * (image.R * p + image.t);
      return Eigen::Vector2d(q.head<2>() / q.z());
    };
    for (int j = 0; j < kBodyJoints; ++j) {
      image.pixels[j] = project(truth.position[j]);
      image.confidence[j] = 1.0;
    }
    Skeleton noisy = truth;
    for (auto& p : noisy.position) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const PoseFit a = with.fit(noisy, &image), b = without.fit(noisy);
    for (int j = 0; j < kBodyJoints; ++j) {
      err3dWith += (a.joints[j] - truth.position[j]).norm();
      err3dWithout += (b.joints[j] - truth.position[j]).norm();
      pixWith += (project(a.joints[j]) - image.pixels[j]).norm();
      pixWithout += (project(b.joints[j]) - image.pixels[j]).norm();
      ++n;
    }
  }
  std::printf("with image joints: %.1f mm, %.1f px; without: %.1f mm, %.1f px\n", 1e3 * err3dWith / n, pixWith / n,
              1e3 * err3dWithout / n, pixWithout / n);
  EXPECT_LT(pixWith, 0.6 * pixWithout);
  EXPECT_LT(err3dWith, err3dWithout);
}

// Image joints from a skeleton stream: the joints the layout has itself, with their pixels and
// confidences; joints it only implies (spine points, the pelvis between the hips) are left out.
TEST(PoseFit, ImageJointsFromAnImageSkeletonOfAnyLayout) {
  const JointLayout& coco = jointLayout("coco-17");
  Skeleton image(coco);
  for (int j = 0; j < coco.size(); ++j) {
    image.position[j] = Eigen::Vector3d(100 + 10 * j, 200 + 5 * j, 0);
    image.confidence[j] = 0.9;
  }
  image.confidence[coco.indexOf(Landmark::LWrist)] = 0;
  Camera c;
  c.K << 900, 0, 320, 0, 900, 240, 0, 0, 1;
  c.t = Eigen::Vector3d(0, 0, 3);
  const ImageJoints got = imageJointsOf(image, c, 0.3);
  EXPECT_EQ(got.weight, 0.3);
  EXPECT_EQ(got.K, c.K);
  EXPECT_EQ(got.t, c.t);
  const JointLayout& smpl = jointLayout("smpl-24");
  const int knee = smpl.indexOf(Landmark::LKnee), wrist = smpl.indexOf(Landmark::LWrist), spine = smpl.indexOf(Landmark::SpineMid);
  EXPECT_NEAR(got.confidence[knee], 0.9, 1e-12);
  EXPECT_LT((got.pixels[knee] - image.position[coco.indexOf(Landmark::LKnee)].head<2>()).norm(), 1e-9);
  EXPECT_EQ(got.confidence[wrist], 0.0);  // not seen
  EXPECT_EQ(got.confidence[spine], 0.0);  // not in coco-17: derived, not measured
  EXPECT_EQ(got.confidence[smpl.indexOf(Landmark::Pelvis)], 0.0);
}
