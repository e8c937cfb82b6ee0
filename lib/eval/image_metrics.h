// The paper's evaluation measures (Table 1, Figure 7): SSIM and PSNR between a generated frame
// and the real one (OpenCV's quality module), over the whole frame or a box around the person,
// and the Brenner gradient, a sharpness measure of a texture. And the 2D baseline the paper's
// rivals amount to: the reference photo warped piecewise-affinely by keypoints.
#pragma once

#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/quality/qualityssim.hpp>

namespace at {

struct UvTexelMap;

struct FrameScores {
  double ssim = 0;  // mean over channels, 0..1
  double psnr = 0;  // dB, mean over channels (capped at 100 for identical images)
};
// `a` and `b` of one size and type (8-bit, 1 or 3 channels); `box` empty: the whole frame.
FrameScores compareFrames(const cv::Mat& a, const cv::Mat& b, const cv::Rect& box = {});

// The avatar papers' masked protocol (ZJU-MoCap's, as Neural Body and GauHuman report it): each
// image black outside its own person mask (8-bit, non-zero: the person), then the two compared
// inside `box`. The background does not count; a body drawn where there is none, or missing
// where there is one, does, against black.
FrameScores compareMasked(const cv::Mat& real, const cv::Mat& realMask, const cv::Mat& candidate,
                          const cv::Mat& candidateMask, const cv::Rect& box);
// `image` where `mask` is non-zero, black elsewhere.
cv::Mat blackOutside(const cv::Mat& image, const cv::Mat& mask);

// Several candidates against one real frame: the real frame's SSIM statistics are computed once.
class FrameComparer {
 public:
  FrameComparer(const cv::Mat& real, const cv::Rect& box = {});
  FrameScores compare(const cv::Mat& candidate) const;

 private:
  cv::Mat real_;
  cv::Rect box_;
  cv::Ptr<cv::quality::QualitySSIM> ssim_;
};

// `image`'s `box` scaled to `height` rows, its aspect kept (area averaging when it shrinks): the
// person's box at the fixed size the papers compare at (256 or 512 px tall).
cv::Mat scaledBox(const cv::Mat& image, const cv::Rect& box, int height);

// Mean of (I(x+2, y) - I(x, y))^2 over pairs of grey levels (0..255) that both lie where
// `mask` is non-zero (empty mask: everywhere): the Brenner focus measure, higher is sharper.
double brennerGradient(const cv::Mat& image, const cv::Mat& mask = {});

// The Brenner gradient of a UV texture (RGB) over its body texels, an island's edge left out
// (pairs across it are the layout, not the texture). `map` of the texture's size.
double textureBrenner(const cv::Mat& texture, const UvTexelMap& map);

// The box around points (NaN points skipped), grown by `margin` of its height on every side and
// clipped to size; empty when no point is finite.
cv::Rect boxAround(const std::vector<cv::Point2f>& points, cv::Size size, double margin = 0.15);

// Warps `image` so that `from[i]` moves to `to[i]`: a Delaunay triangulation of `from` plus the
// frame's corners, edge middles and a grid outside the person's box (which stay put), each
// triangle mapped by its own affine transform. Points not finite in either list are left out.
cv::Mat piecewiseAffineWarp(const cv::Mat& image, const std::vector<cv::Point2f>& from,
                            const std::vector<cv::Point2f>& to);

// The shift (whole pixels, each way at most `maxShift`) that, applied to mask `moving`, makes it
// overlap mask `fixed` best (silhouette IoU; 8-bit, non-zero: inside), and the IoU before and
// after. Searched at a quarter of the size, then to the pixel around the best. Empty masks: no
// shift. `eval --register-camera` lays a rendered body on the filmed person with it.
struct MaskShift {
  cv::Point shift{0, 0};
  double iouBefore = 0, iouAfter = 0;
};
MaskShift bestMaskShift(const cv::Mat& moving, const cv::Mat& fixed, int maxShift);

}  // namespace at
