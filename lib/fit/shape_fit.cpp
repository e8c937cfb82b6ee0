#include "fit/shape_fit.h"

#include <cmath>
#include <stdexcept>

#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#include <opencv2/core/optim.hpp>
#include <opencv2/imgproc.hpp>

#include "fit/lm_functor.h"

namespace at {

namespace {

Camera scaled(const Camera& c, double s) {
  return resizedCamera(c, std::max(1, static_cast<int>(std::lround(c.width * s))),
                       std::max(1, static_cast<int>(std::lround(c.height * s))));
}

// The image joints' reprojection (robust beyond `huber` pixels) as a function of the body's
// translation, for Eigen's Levenberg-Marquardt.
struct TranslationResiduals : DynamicLmFunctor {
  std::vector<Eigen::Vector3d> joints;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> weights;
  std::vector<const Camera*> cameras;  // each joint's view
  double huber = 10.0;
  int inputs() const { return 3; }
  int values() const { return static_cast<int>(2 * joints.size()); }
  int operator()(const Eigen::VectorXd& tx, Eigen::VectorXd& f) const {
    const Eigen::Vector3d t = tx.head<3>();
    for (size_t j = 0; j < joints.size(); ++j) {
      const Camera& camera = *cameras[j];
      const Eigen::Vector3d c = camera.toCamera(joints[j] + t);
      const double z = std::max(1e-3, c.z());
      const Eigen::Vector2d e(camera.K(0, 0) * c.x() / z + camera.K(0, 2) - pixels[j].x(),
                              camera.K(1, 1) * c.y() / z + camera.K(1, 2) - pixels[j].y());
      // Huber as a reweighted residual: quadratic near, linear far.
      const double n = e.norm(), w = n > huber ? std::sqrt(huber * (2 * n - huber)) / n : 1.0;
      f.segment<2>(2 * j) = weights[j] * w * e;
    }
    return 0;
  }
};

struct PreparedView {
  Camera small;               // the camera at the comparison size
  cv::Mat mask;               // CV_8U 0/255 at that size
  cv::Mat distanceToMask;     // CV_32F, 0 on the mask
  double maskPixels = 0;
  double scale = 1;           // small / full pixels
};

class ShapeObjective : public cv::MinProblemSolver::Function {
 public:
  ShapeObjective(const BodyModel& m, const std::vector<double>& start, const std::vector<ShapeFitView>& views,
                 const ShapeFitOptions& o)
      : m_(m), start_(start), views_(views), options_(o) {
    for (const std::string& name : o.parameters)
      for (size_t k = 0; k < m.shapeParameters.size(); ++k)
        if (m.shapeParameters[k].name == name) index_.push_back(static_cast<int>(k));
    for (const ShapeFitView& v : views) {
      PreparedView p;
      p.scale = static_cast<double>(o.silhouetteHeight) / v.camera.height;
      p.small = scaled(v.camera, p.scale);
      cv::resize(v.mask, p.mask, cv::Size(p.small.width, p.small.height), 0, 0, cv::INTER_AREA);
      p.mask = p.mask > 127;
      cv::distanceTransform(p.mask == 0, p.distanceToMask, cv::DIST_L2, 3);
      p.maskPixels = cv::countNonZero(p.mask);
      if (p.maskPixels < 20) throw std::invalid_argument("a view's person mask is empty or tiny");
      prepared_.push_back(p);
    }
    translations_.resize(views.size());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const ShapeFitView& v : views) mean += v.translation / views.size();
    for (size_t v = 0; v < views.size(); ++v) translations_[v] = o.sharedPlacement ? mean : views[v].translation;
  }

  int getDims() const override { return static_cast<int>(index_.size()); }

  std::vector<double> shapeOf(const double* x) const {
    std::vector<double> s = start_;
    for (size_t k = 0; k < index_.size(); ++k) {
      const ShapeParameter& p = m_.shapeParameters[index_[k]];
      s[index_[k]] = std::clamp(x[k], p.minimum, p.maximum);
    }
    return s;
  }

  double calc(const double* x) const override {
    ++evaluations_;
    double e = 0;
    for (size_t k = 0; k < index_.size(); ++k) {
      const ShapeParameter& p = m_.shapeParameters[index_[k]];
      const double outside = std::max(0.0, p.minimum - x[k]) + std::max(0.0, x[k] - p.maximum);
      const double d = (std::clamp(x[k], p.minimum, p.maximum) - start_[index_[k]]) / options_.priorSigma;
      // The prior in the silhouette's units (comparison-size pixels): a sigma away costs 0.02 px;
      // beyond the range a steep wall, as Nelder-Mead takes no bounds.
      e += 0.02 * d * d + 100 * outside * outside;
    }
    Terms t = evaluate(shapeOf(x));
    return e + t.silhouette + options_.jointWeight * t.joints;
  }

  struct Terms {
    double silhouette = 0, joints = 0, iou = 0;
    std::vector<Eigen::Vector3d> translations;
  };

  // Per view: place the body (translation from the joints), compare silhouettes.
  Terms evaluate(const std::vector<double>& shape) const {
    Terms t;
    const Vertices shaped = shapedVertices(m_, shape);
    const JointPositions rest = regressJoints(m_, shaped);
    // Where each body stands for this shape: the translation that best covers the image joints
    // (warm start: the last), one for all views when they see one body at one moment.
    std::vector<double> jointCost(views_.size(), 0.0);
    std::vector<int> jointsSeen(views_.size(), 0);
    const size_t groups = options_.sharedPlacement ? 1 : views_.size();
    for (size_t g = 0; g < groups; ++g) {
      Eigen::NumericalDiff<TranslationResiduals> residuals;
      std::vector<int> viewOf;
      for (size_t v = 0; v < views_.size(); ++v) {
        if (!options_.sharedPlacement && v != g) continue;
        const ShapeFitView& view = views_[v];
        const PosedSkeleton posed = forwardKinematics(m_, rest, view.pose);
        for (int j = 0; j < kBodyJoints; ++j) {
          if (view.confidence[j] <= 0) continue;
          residuals.joints.push_back(posed.joints[j]);
          residuals.pixels.push_back(view.joints[j]);
          residuals.weights.push_back(view.confidence[j]);
          residuals.cameras.push_back(&view.camera);
          viewOf.push_back(static_cast<int>(v));
        }
      }
      const int used = static_cast<int>(residuals.joints.size());
      Eigen::VectorXd tr = translations_[options_.sharedPlacement ? 0 : g];
      if (used >= 3) {
        Eigen::LevenbergMarquardt<Eigen::NumericalDiff<TranslationResiduals>> lm(residuals);
        lm.parameters.maxfev = 100;
        lm.minimize(tr);
        Eigen::VectorXd f(2 * used);
        residuals(tr, f);
        for (int k = 0; k < used; ++k) {
          jointCost[viewOf[k]] += f.segment<2>(2 * k).squaredNorm();  // squared pixels (Huber beyond 10 px)
          ++jointsSeen[viewOf[k]];
        }
      }
      for (size_t v = 0; v < views_.size(); ++v)
        if (options_.sharedPlacement || v == g) translations_[v] = tr.head<3>();
    }
    for (size_t v = 0; v < views_.size(); ++v) {
      const ShapeFitView& view = views_[v];
      const PreparedView& p = prepared_[v];
      if (jointsSeen[v]) jointCost[v] /= jointsSeen[v];
      t.translations.push_back(translations_[v]);
      const PosedSkeleton posed = forwardKinematics(m_, rest, view.pose, translations_[v]);
      const Vertices skinned = skin(m_, shaped, rest, posed, view.pose);
      const cv::Mat body = bodySilhouette(m_, skinned, p.small);
      cv::Mat distanceToBody;
      cv::distanceTransform(body == 0, distanceToBody, cv::DIST_L2, 3);
      const double outward = cv::countNonZero(body) ? cv::mean(p.distanceToMask, body)[0] : 1e3;
      const double inward = cv::mean(distanceToBody, p.mask)[0];
      // Pixels at the comparison size; the joint error scaled to the same size and squared units.
      t.silhouette += (outward + inward) / views_.size();
      t.joints += std::sqrt(jointCost[v]) * p.scale / views_.size();  // RMS, in pixels at the comparison size
      t.iou += static_cast<double>(cv::countNonZero(body & p.mask)) / std::max(1, cv::countNonZero(body | p.mask)) / views_.size();
    }
    return t;
  }

  int evaluations() const { return evaluations_; }
  const std::vector<int>& indices() const { return index_; }

 private:
  const BodyModel& m_;
  std::vector<double> start_;
  const std::vector<ShapeFitView>& views_;
  ShapeFitOptions options_;
  std::vector<int> index_;
  std::vector<PreparedView> prepared_;
  mutable std::vector<Eigen::Vector3d> translations_;
  mutable int evaluations_ = 0;
};

}  // namespace

cv::Mat bodySilhouette(const BodyModel& m, const Vertices& skin, const Camera& full, double scale) {
  const Camera c = scale == 1.0 ? full : scaled(full, scale);
  cv::Mat out = cv::Mat::zeros(c.height, c.width, CV_8U);
  std::vector<cv::Point> projected(m.skinVertices);
  std::vector<bool> front(m.skinVertices);
  for (int i = 0; i < m.skinVertices; ++i) {
    const Eigen::Vector3d p = c.toCamera(skin.row(i).cast<double>().transpose());
    front[i] = p.z() > 1e-3;
    // 1/16 pixel fixed point for fillConvexPoly's shift.
    projected[i] = front[i] ? cv::Point(cvRound(16 * (c.K(0, 0) * p.x() / p.z() + c.K(0, 2))),
                                        cvRound(16 * (c.K(1, 1) * p.y() / p.z() + c.K(1, 2))))
                            : cv::Point();
  }
  for (const Eigen::Vector3i& t : m.triangles) {
    if (!front[t[0]] || !front[t[1]] || !front[t[2]]) continue;
    const cv::Point tri[3] = {projected[t[0]], projected[t[1]], projected[t[2]]};
    cv::fillConvexPoly(out, tri, 3, cv::Scalar(255), cv::LINE_8, 4);
  }
  return out;
}

ShapeFit fitShape(const BodyModel& m, const std::vector<double>& start, const std::vector<ShapeFitView>& views,
                  const ShapeFitOptions& options) {
  if (views.empty()) throw std::invalid_argument("fitShape: no views");
  if (start.size() != m.shapeParameters.size()) throw std::invalid_argument("fitShape: the start shape has the wrong size");
  cv::Ptr<ShapeObjective> objective = cv::makePtr<ShapeObjective>(m, start, views, options);
  const int dims = objective->getDims();
  ShapeFit out;
  const ShapeObjective::Terms before = objective->evaluate(start);
  out.iouBefore = before.iou;
  cv::Mat x(1, dims, CV_64F);
  for (int k = 0; k < dims; ++k) x.at<double>(k) = start[objective->indices()[k]];
  out.objectiveBefore = objective->calc(x.ptr<double>());
  if (dims > 0) {
    cv::Ptr<cv::DownhillSolver> solver = cv::DownhillSolver::create();
    solver->setFunction(objective);
    solver->setInitStep(cv::Mat(1, dims, CV_64F, cv::Scalar(0.15)));
    solver->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, options.maxEvaluations, 1e-4));
    out.objectiveAfter = solver->minimize(x);
  }
  out.shape = objective->shapeOf(x.ptr<double>());
  const ShapeObjective::Terms after = objective->evaluate(out.shape);
  out.iouAfter = after.iou;
  out.translations = after.translations;
  out.evaluations = objective->evaluations();
  return out;
}

}  // namespace at
