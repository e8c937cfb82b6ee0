// Exemplar-based completion of a hole (Wexler, Shechtman and Irani's "Space-Time Completion", with
// PatchMatch's randomised nearest-neighbour search, Barnes et al. 2009): coarse to fine, each
// pixel of the hole takes the colours that the patches covering it find best matched elsewhere in
// the picture, until patches and picture agree. The distance between patches counts the grey
// gradients beside the colours (as Image Melding does), so the room's edges are continued across
// the hole instead of being smeared, as diffusion (Telea) smears them.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace at {

struct PatchInpaintOptions {
  int patch = 9;              // patch side, pixels (odd)
  int coarsest = 64;          // the hole's larger side at the coarsest scale, pixels: the room's large structures kept
  int emIterations = 6;       // vote-and-search rounds at the coarsest scale (fewer on finer ones)
  int searchIterations = 4;   // PatchMatch passes per round
  double gradientWeight = 1;  // the gradients' weight in the patch distance, as colour's
  std::uint64_t seed = 1;     // the random search's seed: the same input gives the same plate
};

// `rgb` (8-bit, 3 channels) with `hole` (8-bit, non-zero) filled from the rest of `rgb`. Throws
// std::invalid_argument on mismatched inputs; a hole with no pixels outside it to copy from is
// returned as cv::inpaint's Telea would fill it.
cv::Mat patchInpaint(const cv::Mat& rgb, const cv::Mat& hole, const PatchInpaintOptions& options = {});

}  // namespace at
