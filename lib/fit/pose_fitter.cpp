#include "fit/pose_fitter.h"

#include <cmath>

#include <Eigen/Cholesky>

#include <unsupported/Eigen/NonLinearOptimization>

#include "fit/pose_prior.h"

namespace at {

// The pulls on theta, merged into one block of 72 rows: temporal wt |theta - theta(t-1)|^2, rest
// wr |theta|^2 and the prior component's wp (theta - mu)^T Lambda (theta - mu) sum to
// |U (theta - c)|^2 + const with U^T U = A = (wt + wr) I + wp Lambda and c = A^-1 (wt theta(t-1) +
// wp Lambda mu). Same loss as separate rows, less than half the rows for the solver.
struct PoseFitTerms {
  struct Component {
    Eigen::MatrixXd upper;    // U
    Eigen::MatrixXd inverse;  // A^-1
    Eigen::VectorXd pulled;   // wp Lambda mu
  };
  double wt = 0, wr = 0;
  std::vector<Component> components;  // one per prior component (body joints 1..23)
  std::vector<Eigen::VectorXd> centers;  // c per component for this frame
  Eigen::Vector3d rootCenter = Eigen::Vector3d::Zero();
  Eigen::VectorXd previousBody, bodyCenter;  // without a prior: c = wt theta(t-1) / (wt + wr)
};


namespace {
Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Right Jacobian of SO(3) at axis-angle w: R(w + dw) ~= R(w) exp([Jr(w) dw]x).
Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& w) {
  const double t = w.norm();
  const Eigen::Matrix3d k = skew(w);
  if (t < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * k;
  return Eigen::Matrix3d::Identity() - (1 - std::cos(t)) / (t * t) * k + (t - std::sin(t)) / (t * t * t) * k * k;
}

// x = [translation (3), theta of the 24 joints (72)].
constexpr int kParams = 3 + 3 * kBodyJoints;

// How far each smpl-24 joint may turn from its rest orientation (radians): the spine and neck
// little, hips and shoulders most. The root is free.
constexpr std::array<double, kBodyJoints> kAngleLimit = {
    1e9, 2.8, 2.8, 0.9, 2.7, 2.7, 0.7, 1.4, 1.4, 0.7, 1.0, 1.0, 1.2, 0.9, 0.9, 1.2, 2.9, 2.9, 2.7, 2.7, 1.6, 1.6, 1.2, 1.2};

BodyPose poseOf(const Eigen::VectorXd& x) {
  BodyPose p;
  for (int j = 0; j < kBodyJoints; ++j) p[j] = x.segment<3>(3 + 3 * j);
  return p;
}

struct Residuals {
  const BodyModel& model;
  const JointPositions& rest;
  const JointPositions& target;
  const std::array<double, kBodyJoints>& weight;
  const PoseFitTerms& terms;
  const PosePrior* prior;
  double limit;
  std::array<std::vector<int>, kBodyJoints> ancestors;  // strict ancestors of each joint
  // The views of this moment: each one's image joints and the scale of its rows (a pixel as the
  // metres it spans at the subject's depth, times sqrt(lambda_2d)), relative to the 3D rows.
  std::vector<const ImageJoints*> images;
  std::vector<double> imageScales;

  int inputs() const { return kParams; }
  int values() const { return 7 * kBodyJoints + 2 * kBodyJoints * static_cast<int>(images.size()); }

  // Smoothed L1 as a least-squares residual: r = sign(e) sqrt(2 rho(e)), rho = sqrt(e^2 + d^2) - d.
  static double l1(double e, double d) { return (e < 0 ? -1.0 : 1.0) * std::sqrt(2.0 * (std::sqrt(e * e + d * d) - d)); }
  static double l1Slope(double e, double d) {
    const double rho = std::sqrt(e * e + d * d) - d;
    return rho < 1e-12 ? 1.0 / std::sqrt(d) : (std::abs(e) / std::sqrt(e * e + d * d)) / std::sqrt(2.0 * rho);
  }

  int component(const Eigen::VectorXd& x) const { return prior ? prior->bestComponent(x.segment(6, PosePrior::kDims)) : -1; }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const PosedSkeleton posed = forwardKinematics(model, rest, poseOf(x), x.head<3>());
    for (int k = 0; k < kBodyJoints; ++k) f.segment<3>(3 * k) = weight[k] * (posed.joints[k] - target[k]);
    const double root = std::sqrt(std::max(terms.wt + terms.wr, 1e-12));
    f.segment<3>(3 * kBodyJoints) = root * (x.segment<3>(3) - terms.rootCenter);
    const int c = component(x);
    const Eigen::VectorXd body = x.segment(6, PosePrior::kDims);
    if (c >= 0) f.segment(3 * kBodyJoints + 3, PosePrior::kDims) = terms.components[c].upper * (body - terms.centers[c]);
    else f.segment(3 * kBodyJoints + 3, PosePrior::kDims) = root * (body - terms.bodyCenter);
    for (int j = 0; j < kBodyJoints; ++j)
      f[6 * kBodyJoints + j] = limit * std::max(0.0, x.segment<3>(3 + 3 * j).norm() - kAngleLimit[j]);
    for (std::size_t v = 0; v < images.size(); ++v) {
      const ImageJoints* image = images[v];
      const int row0 = 7 * kBodyJoints + 2 * kBodyJoints * static_cast<int>(v);
      for (int k = 0; k < kBodyJoints; ++k) {
        const Eigen::Vector3d p = image->R * posed.joints[k] + image->t;
        const double w = imageScales[v] * std::sqrt(image->confidence[k]);
        if (w == 0.0 || p.z() < 1e-6) {
          f.segment<2>(row0 + 2 * k).setZero();
          continue;
        }
        const Eigen::Vector3d q = image->K * p;
        const Eigen::Vector2d e = q.head<2>() / q.z() - image->pixels[k];
        f[row0 + 2 * k] = w * l1(e.x(), image->smoothing);
        f[row0 + 2 * k + 1] = w * l1(e.y(), image->smoothing);
      }
    }
    return 0;
  }

  int df(const Eigen::VectorXd& x, Eigen::MatrixXd& jac) const {
    const BodyPose pose = poseOf(x);
    const PosedSkeleton posed = forwardKinematics(model, rest, pose, x.head<3>());
    jac.setZero();
    std::array<Eigen::Matrix3d, kBodyJoints> frame;  // W_a Jr(theta_a)
    for (int a = 0; a < kBodyJoints; ++a) frame[a] = posed.world[a].linear() * rightJacobian(pose[a]);
    for (int k = 0; k < kBodyJoints; ++k) {
      if (weight[k] == 0.0) continue;
      jac.block<3, 3>(3 * k, 0) = weight[k] * Eigen::Matrix3d::Identity();
      for (int a : ancestors[k])
        jac.block<3, 3>(3 * k, 3 + 3 * a) = -weight[k] * skew(posed.joints[k] - posed.joints[a]) * frame[a];
    }
    const double root = std::sqrt(std::max(terms.wt + terms.wr, 1e-12));
    jac.block<3, 3>(3 * kBodyJoints, 3) = root * Eigen::Matrix3d::Identity();
    const int c = component(x);
    if (c >= 0) jac.block(3 * kBodyJoints + 3, 6, PosePrior::kDims, PosePrior::kDims) = terms.components[c].upper;
    else jac.block(3 * kBodyJoints + 3, 6, PosePrior::kDims, PosePrior::kDims) = root * Eigen::MatrixXd::Identity(PosePrior::kDims, PosePrior::kDims);
    for (int j = 0; j < kBodyJoints; ++j) {
      const Eigen::Vector3d t = x.segment<3>(3 + 3 * j);
      if (t.norm() > kAngleLimit[j]) jac.block<1, 3>(6 * kBodyJoints + j, 3 + 3 * j) = limit * t.normalized().transpose();
    }
    for (std::size_t v = 0; v < images.size(); ++v) {
      const ImageJoints* image = images[v];
      const int row0 = 7 * kBodyJoints + 2 * kBodyJoints * static_cast<int>(v);
      for (int k = 0; k < kBodyJoints; ++k) {
        const Eigen::Vector3d p = image->R * posed.joints[k] + image->t;
        const double w = imageScales[v] * std::sqrt(image->confidence[k]);
        if (w == 0.0 || p.z() < 1e-6) continue;
        const Eigen::Vector3d q = image->K * p;
        const Eigen::Vector2d e = q.head<2>() / q.z() - image->pixels[k];
        // d(pixel)/d(camera point), then through the world joint's Jacobian.
        Eigen::Matrix<double, 2, 3> dq;
        dq.row(0) = (image->K.row(0) * q.z() - q.x() * image->K.row(2)) / (q.z() * q.z());
        dq.row(1) = (image->K.row(1) * q.z() - q.y() * image->K.row(2)) / (q.z() * q.z());
        Eigen::Matrix<double, 2, 3> d = dq * image->R;
        d.row(0) *= w * l1Slope(e.x(), image->smoothing);
        d.row(1) *= w * l1Slope(e.y(), image->smoothing);
        jac.block<2, 3>(row0 + 2 * k, 0) = d;
        for (int a : ancestors[k])
          jac.block<2, 3>(row0 + 2 * k, 3 + 3 * a) = -d * skew(posed.joints[k] - posed.joints[a]) * frame[a];
      }
    }
    return 0;
  }
};

// The merged pulls for a given temporal weight (0 on the first frame after a reset).
PoseFitTerms makeTerms(const PosePrior* prior, double wt, double wr, double wp) {
  PoseFitTerms t;
  t.wt = wt;
  t.wr = wr;
  if (!prior) return t;
  const int d = PosePrior::kDims;
  for (std::size_t k = 0; k < prior->weights.size(); ++k) {
    const Eigen::MatrixXd lambda = prior->precisionRoots[k] * prior->precisionRoots[k].transpose();
    const Eigen::MatrixXd a = (wt + wr) * Eigen::MatrixXd::Identity(d, d) + wp * lambda;
    Eigen::LLT<Eigen::MatrixXd> llt(a);
    t.components.push_back({llt.matrixU(), llt.solve(Eigen::MatrixXd::Identity(d, d)), wp * lambda * prior->means[k]});
  }
  return t;
}
}  // namespace

PoseFitter::PoseFitter(const BodyModel& model, const std::vector<double>& shape, PoseFitOptions options)
    : model_(model), options_(options), rest_(regressJoints(model, shapedVertices(model, shape))) {}

PoseFitter::~PoseFitter() = default;

void PoseFitter::reset() { havePrevious_ = false; }

void PoseFitter::warmStart(const BodyPose& pose, const Eigen::Vector3d& translation) {
  previous_ = PoseFit{};
  previous_.pose = pose;
  previous_.translation = translation;
  havePrevious_ = true;
}

Skeleton PoseFitter::restSkeleton() const {
  Skeleton s(jointLayout("smpl-24"));
  for (int j = 0; j < kBodyJoints; ++j) {
    s.position[j] = rest_[j];
    s.confidence[j] = 1.0;
  }
  return s;
}

PoseFit PoseFitter::fit(const Skeleton& input, const ImageJoints* image, const FootContacts* planted) {
  return fitViews(input, image, image ? 1 : 0, planted);
}

PoseFit PoseFitter::fit(const Skeleton& input, const std::vector<ImageJoints>& images, const FootContacts* planted) {
  return fitViews(input, images.data(), images.size(), planted);
}

PoseFit PoseFitter::fitViews(const Skeleton& input, const ImageJoints* images, std::size_t views, const FootContacts* planted) {
  const JointLayout& smpl = jointLayout("smpl-24");
  const Skeleton s = convertLayout(input, smpl);
  JointPositions target;
  std::array<double, kBodyJoints> weight;
  int used = 0;
  for (int j = 0; j < kBodyJoints; ++j) {
    target[j] = s.position[j];
    weight[j] = s.valid(j) ? s.confidence[j] : 0.0;
    // Joints the input's layout does not have were derived (spine points, collars, ...): they
    // guide the fit less than measured ones.
    if (input.layout != &smpl && input.layout->indexOf(smpl.landmarks[j]) < 0) weight[j] *= options_.derivedJointWeight;
    used += weight[j] > 0;
  }
  // smpl-24: the pelvis; the left ankle and foot, the right ones.
  weight[0] *= options_.anchorWeight;
  for (int side = 0; side < 2 && planted; ++side)
    if (planted->planted[side])
      for (int j : {7 + side, 10 + side}) weight[j] *= options_.anchorWeight;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(kParams);
  if (havePrevious_) {
    x.head<3>() = previous_.translation;
    for (int j = 0; j < kBodyJoints; ++j) x.segment<3>(3 + 3 * j) = previous_.pose[j];
  } else if (weight[0] > 0) {
    x.head<3>() = target[0] - rest_[0];  // start with the pelvis on the target's
  }
  const PosePrior* prior = options_.prior && !options_.prior->empty() ? options_.prior : nullptr;
  // This frame's centers of the merged pulls (the previous pose enters only through them).
  if (!termsFirst_) {
    termsFirst_ = std::make_unique<PoseFitTerms>(makeTerms(prior, 0.0, options_.restWeight, options_.priorWeight));
    termsTemporal_ = std::make_unique<PoseFitTerms>(makeTerms(prior, options_.temporalWeight, options_.restWeight, options_.priorWeight));
  }
  PoseFitTerms& terms = havePrevious_ ? *termsTemporal_ : *termsFirst_;
  const double wt = terms.wt, wr = terms.wr;
  const Eigen::VectorXd previousBody = x.segment(6, PosePrior::kDims);
  const double share = wt / std::max(wt + wr, 1e-12);
  terms.rootCenter = share * x.segment<3>(3);
  terms.bodyCenter = share * previousBody;
  terms.centers.resize(terms.components.size());
  for (std::size_t k = 0; k < terms.components.size(); ++k)
    terms.centers[k] = terms.components[k].inverse * (wt * previousBody + terms.components[k].pulled);
  if (!havePrevious_) {
    // No previous pose: nothing pulls towards the warm start.
    terms.rootCenter.setZero();
    terms.bodyCenter.setZero();
  }
  Residuals r{model_, rest_, target, weight, terms, prior, std::sqrt(options_.limitWeight), {}};
  for (std::size_t v = 0; v < views; ++v) {
    const ImageJoints& image = images[v];
    // A pixel counts as the metres it spans at the subject's depth (Z / f), so the L1 image term
    // (lambda_2d |e|) and the L2 joint term meet in one unit whatever the image size.
    double depth = 0;
    int seen = 0;
    for (int j = 0; j < kBodyJoints; ++j)
      if (weight[j] > 0) {
        depth += (image.R * target[j] + image.t).z();
        ++seen;
      }
    depth = seen ? std::max(0.1, depth / seen) : 3.0;
    r.images.push_back(&image);
    r.imageScales.push_back(std::sqrt(image.weight * depth / std::max(1.0, image.K(0, 0))));
  }
  for (int k = 0; k < kBodyJoints; ++k)
    for (int a = model_.parents[k]; a >= 0; a = model_.parents[a]) r.ancestors[k].push_back(a);

  PoseFit out;
  if (used >= 3) {
    Eigen::LevenbergMarquardt<Residuals> lm(r);
    lm.parameters.maxfev = options_.maxEvaluations;
    // Warm-started from the last frame, a few steps reach sub-millimetre changes.
    lm.parameters.xtol = 1e-4;
    lm.parameters.ftol = 1e-5;
    lm.minimize(x);
    out.evaluations = static_cast<int>(lm.nfev);
  }
  out.translation = x.head<3>();
  out.pose = poseOf(x);
  const PosedSkeleton posed = forwardKinematics(model_, rest_, out.pose, out.translation);
  out.joints = posed.joints;
  double sum = 0;
  int n = 0;
  for (int j = 0; j < kBodyJoints; ++j)
    if (weight[j] > 0) {
      sum += (posed.joints[j] - target[j]).squaredNorm();
      ++n;
    }
  out.rmsError = n ? std::sqrt(sum / n) : 0.0;
  if (used >= 3) {
    previous_ = out;
    havePrevious_ = true;
  }
  return out;
}

}  // namespace at
