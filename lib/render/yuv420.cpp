#include "render/yuv420.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace at {

namespace {

struct Coefficients {
  int yr, yg, yb, ur, ug, ub, vr, vg, vb, yOffset, cOffset;
};

// One pair of rows (the second the same as the first at an odd last row). The channel order is a
// template argument, and the pointers are restricted, so that the compiler vectorises the loops.
template <int R, int B>
void rowPair(const std::uint8_t* __restrict top, const std::uint8_t* __restrict bottom, int width, bool twoRows,
             std::uint8_t* __restrict yTop, std::uint8_t* __restrict yBottom, std::uint8_t* __restrict u,
             std::uint8_t* __restrict v, const Coefficients k) {
  for (int x = 0; x < width; ++x)
    yTop[x] = static_cast<std::uint8_t>((k.yr * top[4 * x + R] + k.yg * top[4 * x + 1] + k.yb * top[4 * x + B] + k.yOffset) >> 16);
  if (twoRows)
    for (int x = 0; x < width; ++x)
      yBottom[x] = static_cast<std::uint8_t>(
          (k.yr * bottom[4 * x + R] + k.yg * bottom[4 * x + 1] + k.yb * bottom[4 * x + B] + k.yOffset) >> 16);
  const int pairs = width / 2;
  for (int x = 0; x < pairs; ++x) {
    const int a = 8 * x, c = 8 * x + 4;
    const int sr = top[a + R] + top[c + R] + bottom[a + R] + bottom[c + R];
    const int sg = top[a + 1] + top[c + 1] + bottom[a + 1] + bottom[c + 1];
    const int sb = top[a + B] + top[c + B] + bottom[a + B] + bottom[c + B];
    // Full range reaches 128 + 127.5 for pure blue or red: 256 before the clamp.
    u[x] = static_cast<std::uint8_t>(std::min(255, (k.ur * sr + k.ug * sg + k.ub * sb + k.cOffset) >> 16));
    v[x] = static_cast<std::uint8_t>(std::min(255, (k.vr * sr + k.vg * sg + k.vb * sb + k.cOffset) >> 16));
  }
  if (width % 2) {  // the last column counts twice
    const int a = 4 * (width - 1);
    const int sr = 2 * (top[a + R] + bottom[a + R]), sg = 2 * (top[a + 1] + bottom[a + 1]), sb = 2 * (top[a + B] + bottom[a + B]);
    u[pairs] = static_cast<std::uint8_t>(std::min(255, (k.ur * sr + k.ug * sg + k.ub * sb + k.cOffset) >> 16));
    v[pairs] = static_cast<std::uint8_t>(std::min(255, (k.vr * sr + k.vg * sg + k.vb * sb + k.cOffset) >> 16));
  }
}

}  // namespace

void rgbaToI420(const cv::Mat& rgba, bool bgra, const YuvMatrix& m, const I420Planes& out, int x, int y) {
  if (rgba.type() != CV_8UC4) throw std::invalid_argument("rgbaToI420: an 8-bit, 4-channel image");
  if (x % 2 || y % 2) throw std::invalid_argument("rgbaToI420: the corner must be at even coordinates");
  // Fixed point, 16 fraction bits: Y = Kr R + Kg G + Kb B, U = (B - Y) / (2 (1 - Kb)),
  // V = (R - Y) / (2 (1 - Kr)), scaled to the range.
  const double kg = 1 - m.kr - m.kb;
  const double sy = m.fullRange ? 1.0 : 219.0 / 255, sc = m.fullRange ? 1.0 : 224.0 / 255;
  auto fixed = [](double c) { return static_cast<int>(std::lround(c * 65536)); };
  const double du = 2 * (1 - m.kb), dv = 2 * (1 - m.kr);
  // The chroma weights take the sum of four pixels: a quarter of each.
  const Coefficients k{fixed(m.kr * sy),          fixed(kg * sy),           fixed(m.kb * sy),
                       fixed(-m.kr / du * sc / 4), fixed(-kg / du * sc / 4), fixed(0.5 * sc / 4),
                       fixed(0.5 * sc / 4),        fixed(-kg / dv * sc / 4), fixed(-m.kb / dv * sc / 4),
                       ((m.fullRange ? 0 : 16) << 16) + (1 << 15), (128 << 16) + (1 << 15)};
  const int w = rgba.cols, h = rgba.rows;
  // On the caller's thread: beside an encoder on two cores, a parallel loop only waits for a core.
  for (int py = 0; py < (h + 1) / 2; ++py) {
    const bool two = 2 * py + 1 < h;
    const std::uint8_t* top = rgba.ptr<std::uint8_t>(2 * py);
    const std::uint8_t* bottom = rgba.ptr<std::uint8_t>(two ? 2 * py + 1 : 2 * py);
    std::uint8_t* yTop = out.y + (y + 2 * py) * out.yStride + x;
    std::uint8_t* yBottom = two ? yTop + out.yStride : yTop;
    std::uint8_t* u = out.u + (y / 2 + py) * out.uStride + x / 2;
    std::uint8_t* v = out.v + (y / 2 + py) * out.vStride + x / 2;
    if (bgra) rowPair<2, 0>(top, bottom, w, two, yTop, yBottom, u, v, k);
    else rowPair<0, 2>(top, bottom, w, two, yTop, yBottom, u, v, k);
  }
}

}  // namespace at
