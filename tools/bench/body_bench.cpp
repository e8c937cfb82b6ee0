// Benchmark of the body model: load time, joints-only forward kinematics, full linear blend
// skinning (one core), shaping. Usage: body_bench [MODEL.atbm]
#include "bench_main.h"
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "body/model_file.h"

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

int benchMain(int argc, char** argv) {
  const char* env = std::getenv("ACTIONTRANSFER_MODEL");
  const std::string path = argc > 1 ? argv[1] : env ? env : AT_DEFAULT_MODEL;
  auto t = Clock::now();
  const int loads = 5;
  at::BodyModel m;
  for (int i = 0; i < loads; ++i) m = at::loadAnyBodyModel(path);
  const double load = since(t) / loads;

  t = Clock::now();
  const int shapes = 20;
  at::Vertices shaped;
  for (int i = 0; i < shapes; ++i) shaped = at::shapedVertices(m, {0.3 + 0.01 * i, 0.5, 0.6, 0.4, 0.7});
  const double shapeTime = since(t) / shapes;
  const at::JointPositions rest = at::regressJoints(m, shaped);

  std::mt19937 rng(3);
  std::normal_distribution<double> angle(0.0, 0.3);
  std::vector<at::BodyPose> poses(256);
  for (auto& p : poses)
    for (auto& r : p) r = Eigen::Vector3d(angle(rng), angle(rng), angle(rng));

  const int fkRuns = 200000;
  double sink = 0;
  t = Clock::now();
  for (int i = 0; i < fkRuns; ++i) sink += at::forwardKinematics(m, rest, poses[i % poses.size()]).joints[22].x();
  const double fk = since(t) / fkRuns;

  const int lbsRuns = 300;
  t = Clock::now();
  for (int i = 0; i < lbsRuns; ++i) {
    const auto& p = poses[i % poses.size()];
    sink += at::skin(m, shaped, rest, at::forwardKinematics(m, rest, p), p)(100, 1);
  }
  const double lbs = since(t) / lbsRuns;

  std::printf("body model %s: %d skin vertices, %zu triangles, %zu shape directions\n", path.c_str(), m.skinVertices,
              m.triangles.size(), m.shapeDirections.size());
  std::printf("  load model file:             %8.1f ms\n", 1e3 * load);
  std::printf("  shape (all directions):      %8.2f ms\n", 1e3 * shapeTime);
  std::printf("  joints-only FK:              %8.2f us   (target < 20 us)\n", 1e6 * fk);
  std::printf("  FK + LBS of all vertices:    %8.2f ms   (target < 2 ms, one core)\n", 1e3 * lbs);
  return sink == 12345.678 ? 1 : 0;
}
