// Matching a body's outline with a person mask, for the fits that move the body's surface onto
// masks (clothing offsets, the pose against silhouettes): the mask at a comparison size with
// its signed distance and boundary, and the body's rim vertices in a view.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "common/camera.h"

namespace at {

// A view's person mask prepared for matching, at `height` pixels high.
struct PreparedMask {
  Camera camera;           // at the comparison size
  cv::Mat mask;            // CV_8U 0/255
  cv::Mat signedDistance;  // CV_32F pixels: + outside the mask, - inside
  std::vector<cv::Point> boundary;
};
// `mask`: CV_8U at the camera's size, non-zero on the person. Throws std::invalid_argument when
// its size is not the camera's.
PreparedMask prepareMask(const Camera& camera, const cv::Mat& mask, int height);

// The distance to the mask's edge (half a pixel past its outermost pixels' centres): + outside.
cv::Mat signedDistanceTo(const cv::Mat& mask);
float sampleBilinear(const cv::Mat& f, double x, double y);
std::vector<cv::Point> boundaryOf(const cv::Mat& mask);

// A skin vertex on the body's outline in one view, and how its normal moves it there.
struct RimVertex {
  int vertex;
  Eigen::Vector2d pixel;      // its projection
  Eigen::Vector2d direction;  // unit: where the normal moves the projection (outwards)
  double pixelsPerMetre;      // how far
};
// `body`: the body's silhouette in `c` (bodySilhouette of `skinned`).
std::vector<RimVertex> rimVertices(const BodyModel& m, const Vertices& skinned, const Camera& c, const cv::Mat& body);

// One outline match: rim vertex `rim` wants to move `pixels` along its direction (+: outwards).
struct OutlineMatch {
  const RimVertex* rim;
  double pixels;
};
// Both ways, as the clothing fit and the pose refinement use them: every rim vertex on the
// body's outline by the mask's signed distance there (the body to the mask), and every mask
// boundary point outside the body to the nearest rim vertex whose normal moves towards it (the
// mask to the body: a brim, hair, an arm the body does not reach).
std::vector<OutlineMatch> matchOutline(const PreparedMask& p, const cv::Mat& body, const std::vector<RimVertex>& rim);

double silhouetteIou(const cv::Mat& a, const cv::Mat& b);

}  // namespace at
