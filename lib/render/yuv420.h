// RGBA pixels into planar 4:2:0 YUV (I420), the layout H.264 and VP8 encoders take, so that a
// renderer can hand them its frames without a converter converting the whole frame again.
#pragma once

#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

namespace at {

// The colour matrix's luma weights of red and blue (Kr, Kb) and the range: BT.601 by default;
// BT.709 is Kr 0.2126, Kb 0.0722. Limited range puts Y in 16..235 and U, V in 16..240.
struct YuvMatrix {
  double kr = 0.299, kb = 0.114;
  bool fullRange = false;
};

// The three planes of an I420 frame: U and V at half the width and height (rounded up).
struct I420Planes {
  std::uint8_t* y = nullptr;
  std::uint8_t* u = nullptr;
  std::uint8_t* v = nullptr;
  std::size_t yStride = 0, uStride = 0, vStride = 0;
};

// `rgba` (CV_8UC4; RGBA, or BGRA when `bgra`) into the planes with its top-left pixel at (x, y),
// both even. Alpha is dropped. Each chroma sample is that of the 2x2 pixels' mean colour; an odd
// last row or column counts twice.
void rgbaToI420(const cv::Mat& rgba, bool bgra, const YuvMatrix& matrix, const I420Planes& out, int x = 0, int y = 0);

}  // namespace at
