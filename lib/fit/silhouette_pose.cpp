#include "fit/silhouette_pose.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include "fit/shape_fit.h"
#include "fit/lm_functor.h"
#include "fit/silhouette_match.h"

namespace at {

namespace {

// The joints the outline moves: the trunk, neck and head, the legs to the knees, the arms to the
// elbows (smpl-24 numbers). Ankles, feet, wrists and hands stay as the keypoints put them.
constexpr std::array<int, 16> kFreeJoints = {0, 1, 2, 3, 4, 5, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19};
constexpr int kFree = static_cast<int>(kFreeJoints.size());
constexpr std::array<int, 4> kAnchoredJoints = {7, 8, 10, 11};  // ankles and feet

struct MatchTarget {
  int view;
  int vertex;                 // index into the matched vertices
  Eigen::Vector2d pixel;      // where the vertex projected when matched
  Eigen::Vector2d direction;  // along which it should move
  double pixels;              // by how much
  double weight;
};

// The refinement's residuals for fixed matches, as a function of the free parameters
// (root translation, then the free joints' axis-angles).
struct Residuals : DynamicLmFunctor {
  const BodyModel* model;
  const JointPositions* rest;
  BodyPose start;
  Eigen::Vector3d startTranslation;
  const PoseCorrection* previous;
  const SilhouettePoseOptions* options;
  std::vector<Camera> cameras;                              // at the comparison size
  std::vector<int> vertices;                                // the matched skin vertices
  std::vector<Eigen::Vector3d> restPositions;               // theirs, shaped (and pose-blended at the start)
  std::vector<MatchTarget> targets;
  JointPositions startJoints;
  std::array<Eigen::Matrix3d, kBodyJoints> unseen;  // unseenMotionHold at each start joint, times the root of its weight

  int inputs() const { return 3 + 3 * kFree; }
  int values() const {
    return static_cast<int>(targets.size()) + 3 * kFree + 3 + 3 * kAnchoredJoints.size() + 3 * kBodyJoints + (previous ? 3 * kFree + 3 : 0);
  }

  BodyPose poseOf(const Eigen::VectorXd& x) const {
    BodyPose p = start;
    for (int k = 0; k < kFree; ++k) p[kFreeJoints[k]] = x.segment<3>(3 + 3 * k);
    return p;
  }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const BodyPose pose = poseOf(x);
    const PosedSkeleton posed = forwardKinematics(*model, *rest, pose, x.head<3>());
    // Skinning transforms in double (the numeric derivative's steps are tiny).
    std::array<Eigen::Matrix<double, 3, 4>, kBodyJoints> a;
    for (int k = 0; k < kBodyJoints; ++k) {
      Eigen::Isometry3d t = posed.world[k];
      t.translation() -= t.linear() * (*rest)[k];
      a[k] = t.matrix().topRows<3>();
    }
    std::vector<Eigen::Vector3d> world(vertices.size());
    for (size_t i = 0; i < vertices.size(); ++i) {
      const auto& w = model->skinWeights[vertices[i]];
      Eigen::Matrix<double, 3, 4> t = static_cast<double>(w[0].weight) * a[w[0].joint];
      for (int k = 1; k < 4; ++k)
        if (w[k].weight != 0.0f) t += static_cast<double>(w[k].weight) * a[w[k].joint];
      world[i] = t.leftCols<3>() * restPositions[i] + t.col(3);
    }
    int r = 0;
    for (const MatchTarget& q : targets) {
      const Eigen::Vector2d p = cameras[q.view].project(world[q.vertex]);
      f[r++] = q.weight * (q.direction.dot(p - q.pixel) - q.pixels);
    }
    const double sp = std::sqrt(options->poseWeight), st = std::sqrt(options->translationWeight);
    for (int k = 0; k < kFree; ++k) f.segment<3>(r + 3 * k) = sp * (pose[kFreeJoints[k]] - start[kFreeJoints[k]]);
    r += 3 * kFree;
    f.segment<3>(r) = st * (x.head<3>() - startTranslation);
    r += 3;
    const double sf = std::sqrt(options->footWeight);
    for (int j : kAnchoredJoints) {
      f.segment<3>(r) = sf * (posed.joints[j] - startJoints[j]);
      r += 3;
    }
    for (int j = 0; j < kBodyJoints; ++j) {
      f.segment<3>(r) = unseen[j] * (posed.joints[j] - startJoints[j]);
      r += 3;
    }
    if (previous) {
      const double s = std::sqrt(options->temporalWeight);
      for (int k = 0; k < kFree; ++k) {
        const int j = kFreeJoints[k];
        f.segment<3>(r + 3 * k) = s * ((pose[j] - start[j]) - previous->rotation[j]);
      }
      r += 3 * kFree;
      f.segment<3>(r) = s * ((x.head<3>() - startTranslation) - previous->translation);
    }
    return 0;
  }
};

}  // namespace

// A camera sees motion across its line of sight (I - r r^T for the ray r), the views add up, and
// each direction of the sum's eigenbasis seen less than half as well as the best is held, in
// proportion to how much less.
Eigen::Matrix3d unseenMotionHold(const std::vector<Camera>& cameras, const Eigen::Vector3d& point) {
  Eigen::Matrix3d seen = Eigen::Matrix3d::Zero();
  for (const Camera& c : cameras) {
    const Eigen::Vector3d ray = (point - c.centre()).normalized();
    seen += Eigen::Matrix3d::Identity() - ray * ray.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(seen);
  const double best = e.eigenvalues().maxCoeff();
  Eigen::Matrix3d hold = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const double held = best > 0 ? std::max(0.0, 1.0 - 2.0 * e.eigenvalues()[i] / best) : 1.0;
    hold += held * e.eigenvectors().col(i) * e.eigenvectors().col(i).transpose();
  }
  return hold;
}

SilhouettePoseFit refinePoseToSilhouettes(const BodyModel& m, const Vertices& shaped, const JointPositions& rest,
                                         const BodyPose& start, const Eigen::Vector3d& translation,
                                         const std::vector<SilhouetteView>& views, const PoseCorrection* previous,
                                         const SilhouettePoseOptions& o) {
  if (views.empty()) throw std::invalid_argument("refinePoseToSilhouettes: no views");
  std::vector<PreparedMask> masks;
  for (const SilhouetteView& v : views) masks.push_back(prepareMask(v.camera, v.mask, o.silhouetteHeight));
  const Vertices blended = poseBlendedVertices(m, shaped, start);
  const auto silhouettes = [&](const BodyPose& pose, const Eigen::Vector3d& t, std::vector<cv::Mat>& bodies, Vertices& skinned,
                                std::vector<double>* ious = nullptr) {
    const PosedSkeleton posed = forwardKinematics(m, rest, pose, t);
    skinned = skin(m, shaped, rest, posed, pose);
    bodies.clear();
    double iou = 0;
    for (const PreparedMask& p : masks) {
      bodies.push_back(bodySilhouette(m, skinned, p.camera));
      const double v = silhouetteIou(bodies.back(), p.mask);
      if (ious) ious->push_back(v);
      iou += v;
    }
    return iou / masks.size();
  };

  Residuals r;
  r.model = &m;
  r.rest = &rest;
  r.start = start;
  r.startTranslation = translation;
  r.previous = previous;
  r.options = &o;
  for (const PreparedMask& p : masks) r.cameras.push_back(p.camera);
  r.startJoints = forwardKinematics(m, rest, start, translation).joints;
  for (int j = 0; j < kBodyJoints; ++j) r.unseen[j] = std::sqrt(o.unseenWeight) * unseenMotionHold(r.cameras, r.startJoints[j]);
  Eigen::VectorXd x(r.inputs());
  x.head<3>() = translation;
  for (int k = 0; k < kFree; ++k) x.segment<3>(3 + 3 * k) = start[kFreeJoints[k]];

  SilhouettePoseFit out;
  std::vector<cv::Mat> bodies;
  Vertices skinned;
  out.iouBefore = silhouettes(start, translation, bodies, skinned, &out.viewIouBefore);
  const double maxPixels = o.maxMatchFraction * o.silhouetteHeight;
  for (int round = 0; round < o.rounds; ++round) {
    if (round > 0) silhouettes(r.poseOf(x), x.head<3>(), bodies, skinned);
    r.vertices.clear();
    r.restPositions.clear();
    r.targets.clear();
    std::vector<int> slot(m.skinVertices, -1);
    for (size_t v = 0; v < masks.size(); ++v) {
      const std::vector<RimVertex> rim = rimVertices(m, skinned, masks[v].camera, bodies[v]);
      std::vector<OutlineMatch> matches = matchOutline(masks[v], bodies[v], rim);
      matches.erase(std::remove_if(matches.begin(), matches.end(), [&](const OutlineMatch& q) { return std::abs(q.pixels) > maxPixels; }),
                    matches.end());
      if (matches.empty()) continue;
      // Each view counts as its mean squared outline error, however long its outline.
      const double share = 1.0 / std::sqrt(static_cast<double>(matches.size()));
      for (const OutlineMatch& q : matches) {
        const int i = q.rim->vertex;
        if (slot[i] < 0) {
          slot[i] = static_cast<int>(r.vertices.size());
          r.vertices.push_back(i);
          r.restPositions.push_back(blended.row(i).cast<double>().transpose());
        }
        const double e = std::abs(q.pixels);
        const double huber = e <= o.robustPixels ? 1.0 : std::sqrt(o.robustPixels / e);
        r.targets.push_back({static_cast<int>(v), slot[i], q.rim->pixel, q.rim->direction, q.pixels, share * huber});
      }
    }
    out.matches = static_cast<int>(r.targets.size());
    if (r.targets.empty()) break;
    Eigen::NumericalDiff<Residuals> numeric(r);
    Eigen::LevenbergMarquardt<Eigen::NumericalDiff<Residuals>> lm(numeric);
    lm.parameters.maxfev = o.evaluationsPerRound;
    lm.parameters.xtol = 1e-5;
    lm.parameters.ftol = 1e-5;
    lm.minimize(x);
  }
  const BodyPose refined = r.poseOf(x);
  out.iouAfter = silhouettes(refined, x.head<3>(), bodies, skinned, &out.viewIouAfter);
  out.kept = out.iouAfter > out.iouBefore;
  if (!out.kept) {
    out.pose = start;
    out.translation = translation;
    out.iouAfter = out.iouBefore;
    out.viewIouAfter = out.viewIouBefore;
    if (!previous) return out;
    out.correction = *previous;  // what the next frame is held near stays as it was
    BodyPose carried = start;
    for (int j = 0; j < kBodyJoints; ++j) carried[j] += previous->rotation[j];
    std::vector<double> ious;
    const double iou = silhouettes(carried, translation + previous->translation, bodies, skinned, &ious);
    if (iou >= out.iouBefore) {
      out.pose = carried;
      out.translation = translation + previous->translation;
      out.iouAfter = iou;
      out.viewIouAfter = ious;
      out.carried = true;
    }
    return out;
  }
  out.pose = refined;
  out.translation = x.head<3>();
  for (int k = 0; k < kBodyJoints; ++k) out.correction.rotation[k] = refined[k] - start[k];
  out.correction.translation = out.translation - translation;
  return out;
}

}  // namespace at
