// Benchmark of skeleton -> pose fitting: ms per frame and MPJPE on the CMU walk and hop retargeted
// to the model's bones, with and without the pose prior; and the pose refined against two
// 1080x1920 person masks (refine, target): ms per frame.
// Usage: fit_bench MODEL.atbm PRIOR.json [DATA_DIR]
#include "bench_main.h"
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "body/model_file.h"
#include "fit/pose_fitter.h"
#include "fit/pose_prior.h"
#include "fit/shape_fit.h"
#include "fit/silhouette_pose.h"
#include "common/camera.h"
#include "render/body_framing.h"
#include "motion/motion_stream.h"
#include "skeleton/retarget.h"

int benchMain(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: fit_bench MODEL.atbm PRIOR.json [DATA_DIR]\n");
    return 2;
  }
  const char* env = std::getenv("ACTIONTRANSFER_DATA");
  const std::string data = argc > 3 ? argv[3] : env ? env : AT_DEFAULT_DATA;
  const at::BodyModel model = at::loadAnyBodyModel(argv[1]);
  const at::PosePrior prior = at::loadPosePrior(argv[2]);
  for (const char* clip : {"131_01.bvh", "131_03.bvh"}) {
    const at::SkeletonSequence seq = at::readMotionFile(data + "/mocap/cmu/" + clip);
    for (bool withPrior : {true, false}) {
      at::PoseFitOptions o;
      o.prior = withPrior ? &prior : nullptr;
      at::PoseFitter fitter(model, model.defaultShape(), o);
      at::RetargetOptions ro;
      ro.targetBranches = true;
      at::Retargeter r(fitter.restSkeleton(), ro);
      std::vector<at::Skeleton> frames;
      for (const auto& f : seq.frames) frames.push_back(r.process(f, 1.0 / seq.fps));
      std::vector<double> errors;
      const auto t0 = std::chrono::steady_clock::now();
      for (const auto& f : frames) {
        const at::PoseFit fit = fitter.fit(f);
        double sum = 0;
        for (int j = 0; j < at::kBodyJoints; ++j) sum += (fit.joints[j] - f.position[j]).norm();
        errors.push_back(sum / at::kBodyJoints);
      }
      const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / frames.size();
      std::sort(errors.begin(), errors.end());
      std::printf("%-11s %-13s %6.3f ms/frame   MPJPE median %5.1f mm, worst %5.1f mm (%zu frames)\n", clip,
                  withPrior ? "with prior" : "without prior", ms, 1e3 * errors[errors.size() / 2], 1e3 * errors.back(),
                  frames.size());
    }
  }
  {
    // A body whose left arm and back the keypoints put off, against its true masks in two cameras.
    const at::Vertices shaped = at::shapedVertices(model, model.defaultShape());
    const at::JointPositions rest = at::regressJoints(model, shaped);
    at::BodyPose truth = at::restPose();
    truth[16] = Eigen::Vector3d(0, 0, -1.0);
    truth[17] = Eigen::Vector3d(0, 0, 1.0);
    truth[3] = Eigen::Vector3d(0.2, 0, 0.1);
    const Eigen::Vector3d t(0, 0.95, 0);
    const at::Vertices skinned = at::skin(model, shaped, rest, at::forwardKinematics(model, rest, truth, t), truth);
    std::vector<at::SilhouetteView> views;
    for (double yaw : {20.0, 100.0}) {
      const Eigen::Vector3d facing(std::sin(yaw * M_PI / 180), 0, std::cos(yaw * M_PI / 180));
      const at::Camera c = at::cameraFramingBody(1080, 1920, skinned, facing, 45);
      views.push_back({c, at::bodySilhouette(model, skinned, c)});
    }
    at::BodyPose start = truth;
    start[16] = Eigen::Vector3d(0, 0, -0.8);
    start[3] = Eigen::Vector3d(0, 0, 0);
    const int runs = 10;
    at::SilhouettePoseFit fit;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < runs; ++i) fit = at::refinePoseToSilhouettes(model, shaped, rest, start, t, views);
    const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / runs;
    std::printf("silhouette refinement, 2 views of 1080x1920: %6.1f ms/frame   IoU %.3f -> %.3f (%d matches)\n", ms, fit.iouBefore,
                fit.iouAfter, fit.matches);
  }
  return 0;
}
