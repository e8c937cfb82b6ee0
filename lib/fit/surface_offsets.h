// Clothing and hair over the shaped body (Alldieck et al., Video Avatars, CVPR 2018): one offset
// per skin vertex along the shaped body's normal, fitted so that the body's outline meets the
// person masks of all views. Each round matches the outline both ways, in each view:
// - every rim vertex (on the body's outline, its normal across the line of sight) is moved along
//   its normal by the mask's signed distance at its projection (the body to the mask);
// - every mask boundary point outside the body pulls the nearest rim vertex out to it (the mask
//   to the body: a cap's brim, hair, loose shorts that no rim vertex's distance sees);
// each vertex takes the median of what its views want (clothing is in every view, a pose error
// in one); then one sparse least-squares solve joins them with a Laplacian smoothness term and a
// pull towards the bare body where nothing is seen, and the offsets are bounded (clothes are
// thin; a mask far from the body is a pose error, not clothing, and is not matched).
// The poses, cameras and shape are held.
#pragma once

#include <vector>

#include "body/body_model.h"
#include "fit/shape_fit.h"

namespace at {

constexpr double kMaxOutwardOffset = 0.08;  // metres: hair, a hood, a loose coat
constexpr double kMaxInwardOffset = 0.03;   // metres: the shape's body is a little too wide

struct SurfaceOffsetOptions {
  int silhouetteHeight = 360;   // pixels the masks are compared at
  int rounds = 5;               // match, solve
  double smoothness = 100;      // the Laplacian term's weight against one match (both in metres)
  double damping = 0.001;        // towards the bare body
  double maxOutward = kMaxOutwardOffset, maxInward = kMaxInwardOffset;
  // Feet and hands: shoes and gloves at most; BlazePose's masks are rough there, and the soles
  // must stay where the retargeting put them (on the floor).
  double extremityBound = 0.01;
  double matchBeyond = 0.05;    // metres past the bounds at which a mask is not matched
};

struct SurfaceOffsetFit {
  std::vector<float> offsets;   // per skin vertex, metres along the normal
  double iouBefore = 0, iouAfter = 0;  // mean over the views, at the comparison size
  int matches = 0;              // outline matches in the last round, all views
};

// `shape`: the body's shape; each view's camera, pose, translation and mask (joints unused).
SurfaceOffsetFit fitSurfaceOffsets(const BodyModel& m, const std::vector<double>& shape,
                                   const std::vector<ShapeFitView>& views, const SurfaceOffsetOptions& options = {});

}  // namespace at
