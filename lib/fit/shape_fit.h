// Photos -> one body shape for all of them (DESIGN.md "Fitting", the paper's shape generation):
// with each view's pose and camera held, the shape parameters are searched (OpenCV's
// Nelder-Mead; the objective is not smooth) to make the body's silhouette agree with every
// view's person mask (mean distance of model pixels to the mask and of mask pixels to the model,
// both ways) and its joints with the image landmarks, under a prior towards the average body.
// Each view's body keeps its pose; its position is solved anew for each shape (a taller body
// stands elsewhere to cover the same joints). Silhouettes are compared at a reduced size.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "common/camera.h"

namespace at {

struct ShapeFitView {
  Camera camera;
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  cv::Mat mask;                                      // CV_8U at the camera's size, non-zero on the person
  std::array<Eigen::Vector2d, kBodyJoints> joints{}; // image positions of smpl-24 joints, pixels
  std::array<double, kBodyJoints> confidence{};      // 0: not seen
};

struct ShapeFitOptions {
  std::vector<std::string> parameters = {"gender", "age", "muscle", "weight", "height", "proportions"};
  double priorSigma = 0.35;        // per parameter (range 0..1), around the start
  double jointWeight = 1.0;        // against the silhouette term
  int silhouetteHeight = 240;      // pixels the masks are compared at
  int maxEvaluations = 400;
  // The views see one body at one moment in calibrated cameras (one translation for all, which
  // fixes the body's size); otherwise each photo's body stands on its own and its size is
  // unknown to the images (a bigger body further away looks the same): the prior keeps it.
  bool sharedPlacement = false;
};

struct ShapeFit {
  std::vector<double> shape;                        // all of the model's parameters
  std::vector<Eigen::Vector3d> translations;        // per view, for the new shape
  double iouBefore = 0, iouAfter = 0;               // mean silhouette IoU over the views
  double objectiveBefore = 0, objectiveAfter = 0;
  int evaluations = 0;
};

ShapeFit fitShape(const BodyModel& m, const std::vector<double>& start, const std::vector<ShapeFitView>& views,
                  const ShapeFitOptions& options = {});

// The body's silhouette in a view (CV_8U, 255 on the body) at `scale` of the camera's size.
cv::Mat bodySilhouette(const BodyModel& m, const Vertices& skin, const Camera& camera, double scale = 1.0);

}  // namespace at
