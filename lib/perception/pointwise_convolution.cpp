#include "perception/pointwise_convolution.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "perception/convolution_layer.h"

namespace at {

namespace {

// Vectors of floats (GCC's vector extensions): each lane is computed as plain float arithmetic
// would, whatever the width, so every width below gives the same bits.
typedef float Floats16 __attribute__((vector_size(64)));
typedef float Floats8 __attribute__((vector_size(32)));
typedef float Floats4 __attribute__((vector_size(16)));

template <typename V>
inline __attribute__((always_inline)) void load(V& v, const float* p) {
  std::memcpy(&v, p, sizeof v);
}

// CO output channels by NV vectors of pixels of one plane: the sums stay in registers while the
// input channels go by (each adds one row of pixels, loaded once for all CO channels). `in` and
// `out` step by `plane` floats a channel; `w` holds CO rows of `inputs` weights.
template <int CO, int NV, typename V>
inline __attribute__((always_inline)) void pointwiseBlock(const float* in, size_t plane, int inputs, const float* w,
                                                          const float* bias, float* out) {
  constexpr int lanes = sizeof(V) / sizeof(float);
  V acc[CO][NV];
  for (int c = 0; c < CO; ++c) {
    V start{};
    for (int l = 0; l < lanes; ++l) start[l] = bias[c];  // a broadcast, -0.0 kept as it is
    for (int k = 0; k < NV; ++k) acc[c][k] = start;
  }
  for (int i = 0; i < inputs; ++i) {
    const float* x = in + i * plane;
    V row[NV];
    for (int k = 0; k < NV; ++k) load(row[k], x + k * lanes);
    for (int c = 0; c < CO; ++c) {
      const float weight = w[c * inputs + i];
      for (int k = 0; k < NV; ++k) acc[c][k] += weight * row[k];
    }
  }
  for (int c = 0; c < CO; ++c)
    for (int k = 0; k < NV; ++k) std::memcpy(out + c * plane + k * lanes, &acc[c][k], sizeof(V));
}

// The last pixels of a plane (fewer than 4), one at a time.
template <int CO>
void pointwiseSingle(const float* in, size_t plane, int inputs, const float* w, const float* bias, float* out) {
  float acc[CO];
  for (int c = 0; c < CO; ++c) acc[c] = bias[c];
  for (int i = 0; i < inputs; ++i)
    for (int c = 0; c < CO; ++c) acc[c] += w[c * inputs + i] * in[i * plane];
  for (int c = 0; c < CO; ++c) out[c * plane] = acc[c];
}

// A tile of CO channels by PB pixels, in strips of NV vectors of V side by side.
template <int CO, int PB, int NV, typename V>
inline __attribute__((always_inline)) void pointwiseTile(const float* in, size_t plane, int inputs, const float* w,
                                                         const float* bias, float* out) {
  constexpr int strip = NV * static_cast<int>(sizeof(V) / sizeof(float));
  static_assert(PB % strip == 0, "a tile is whole strips");
  for (int p = 0; p < PB; p += strip) pointwiseBlock<CO, NV, V>(in + p, plane, inputs, w, bias, out + p);
}

using BlockFunction = void (*)(const float*, size_t, int, const float*, const float*, float*);
constexpr int kPixelWidths[] = {32, 16, 8, 4, 1};

// Each processor's tiles, 8 channels and 1 by 32, 16, 8, 4 pixels, as many sums in registers as
// it has room for: AVX-512 holds 8 x 32 in 16 of its 32 registers, AVX2 4 x 16 in 8 of its 16,
// SSE 8 x 4. Picked once, at the first call.
struct Tiles {
  BlockFunction eight[5], one[5];
};

#if defined(__x86_64__) && defined(__GNUC__)
#define AT_TILES(NAME, TARGET, V32, NV32, V16, NV16)                                                        \
  template <int CO, int PB>                                                                                 \
  __attribute__((target(TARGET))) void NAME(const float* in, size_t plane, int inputs, const float* w,      \
                                            const float* bias, float* out) {                                \
    if constexpr (CO == 8 && PB == 32) pointwiseTile<CO, PB, NV32, V32>(in, plane, inputs, w, bias, out); \
    else if constexpr (PB >= 16) pointwiseTile<CO, PB, NV16, V16>(in, plane, inputs, w, bias, out);         \
    else if constexpr (PB == 8) pointwiseTile<CO, PB, 1, Floats8>(in, plane, inputs, w, bias, out);         \
    else pointwiseTile<CO, PB, 1, Floats4>(in, plane, inputs, w, bias, out);                               \
  }
AT_TILES(tileAvx512, "avx512f", Floats16, 2, Floats16, 1)
#undef AT_TILES
// AVX2 has 16 registers: 8 channels by 16 pixels would spill, so a tile of 16 pixels or more goes
// as two halves of 4 channels by 16 (8 sums, each input row loaded for 4 channels), which loads
// fewer weights a product than 8 channels by 8.
template <int CO, int PB>
__attribute__((target("avx2"))) void tileAvx2(const float* in, size_t plane, int inputs, const float* w,
                                              const float* bias, float* out) {
  if constexpr (PB >= 16) {
    constexpr int part = CO == 8 ? 4 : 1;
    for (int c = 0; c < CO; c += part)
      pointwiseTile<part, PB, 2, Floats8>(in, plane, inputs, w + c * inputs, bias + c, out + c * plane);
  } else if constexpr (PB == 8) {
    pointwiseTile<CO, PB, 1, Floats8>(in, plane, inputs, w, bias, out);
  } else {
    pointwiseTile<CO, PB, 1, Floats4>(in, plane, inputs, w, bias, out);
  }
}
#endif

template <int CO, int PB>
void tileBaseline(const float* in, size_t plane, int inputs, const float* w, const float* bias, float* out) {
  pointwiseTile<CO, PB, 1, Floats4>(in, plane, inputs, w, bias, out);
}

#define AT_TILE_SET(T) \
  Tiles { {T<8, 32>, T<8, 16>, T<8, 8>, T<8, 4>, pointwiseSingle<8>}, {T<1, 32>, T<1, 16>, T<1, 8>, T<1, 4>, pointwiseSingle<1>} }

const Tiles* tilesFor(PointwiseCode code) {
  static const Tiles baseline = AT_TILE_SET(tileBaseline);
#if defined(__x86_64__) && defined(__GNUC__)
  static const Tiles avx512 = AT_TILE_SET(tileAvx512), avx2 = AT_TILE_SET(tileAvx2);
  static const bool hasAvx512 = __builtin_cpu_supports("avx512f"), hasAvx2 = __builtin_cpu_supports("avx2");
  switch (code) {
    case PointwiseCode::Best: return hasAvx512 ? &avx512 : hasAvx2 ? &avx2 : &baseline;
    case PointwiseCode::Avx512: return hasAvx512 ? &avx512 : nullptr;
    case PointwiseCode::Avx2: return hasAvx2 ? &avx2 : nullptr;
    case PointwiseCode::Baseline: return &baseline;
  }
  return nullptr;
#else
  return code == PointwiseCode::Best || code == PointwiseCode::Baseline ? &baseline : nullptr;
#endif
}
#undef AT_TILE_SET

BlockFunction blockFor(const Tiles& tiles, int channels, int pixels) {
  const int k = static_cast<int>(std::find(std::begin(kPixelWidths), std::end(kPixelWidths), pixels) - kPixelWidths);
  return channels == 8 ? tiles.eight[k] : tiles.one[k];
}

struct Span {
  int start, width;
};

// out (N x F x plane) = weights (F x inputs a group) * in (N x C x plane) + bias, then the
// activation, in tiles of a block of output channels by a run of pixels, spread over OpenCV's
// threads.
void pointwise(const cv::Mat& in, const cv::Mat& weights, const std::vector<float>& bias, cv::Mat& out,
               const Activations& activations, const Tiles& tiles) {
  const int batch = in.size[0], channels = in.size[1], filters = weights.size[0], inputs = weights.size[1];
  const int groups = channels / inputs, perGroup = filters / groups;
  const size_t plane = static_cast<size_t>(in.size[2]) * in.size[3];
  // A plane in runs of 32 pixels, its end in narrower ones; a group's filters in blocks of 8, its
  // last few one at a time.
  std::vector<Span> runs, blocks;
  for (size_t p = 0; p < plane;) {
    const int width = *std::find_if(std::begin(kPixelWidths), std::end(kPixelWidths),
                                    [&](int w) { return p + w <= plane; });
    runs.push_back({static_cast<int>(p), width});
    p += width;
  }
  for (int g = 0; g < groups; ++g)
    for (int f = 0; f < perGroup;) {
      const int width = f + 8 <= perGroup ? 8 : 1;
      blocks.push_back({g * perGroup + f, width});
      f += width;
    }
  const float* src = in.ptr<float>();
  const float* w = weights.ptr<float>();
  float* dst = out.ptr<float>();
  const int perImage = static_cast<int>(runs.size() * blocks.size());
  cv::parallel_for_(cv::Range(0, batch * perImage), [&](const cv::Range& r) {
    for (int t = r.start; t < r.end; ++t) {
      const int n = t / perImage, run = t % perImage / static_cast<int>(blocks.size()),
                block = t % static_cast<int>(blocks.size());
      const Span pixels = runs[run], outputs = blocks[block];
      const int group = outputs.start / perGroup;
      float* o = dst + (static_cast<size_t>(n) * filters + outputs.start) * plane + pixels.start;
      blockFor(tiles, outputs.width, pixels.width)(src + (static_cast<size_t>(n) * channels + group * inputs) * plane +
                                                pixels.start,
                                            plane, inputs, w + static_cast<size_t>(outputs.start) * inputs,
                                            bias.data() + outputs.start, o);
      for (const auto& activation : activations)
        activation->forwardSlice(o, o, pixels.width, plane, outputs.start, outputs.start + outputs.width);
    }
  });
}

class PointwiseLayer : public OwnConvolutionLayer {
 public:
  explicit PointwiseLayer(const cv::dnn::LayerParams& p) : OwnConvolutionLayer(p, "PointwiseConvolution") {
    bias_.assign(blobs[0].size[0], 0.f);
    if (blobs.size() > 1) {
      const cv::Mat b = blobs[1].reshape(1, 1);
      CV_Assert(static_cast<int>(b.total()) == blobs[0].size[0] && b.type() == CV_32F);
      std::copy(b.ptr<float>(), b.ptr<float>() + b.total(), bias_.begin());
    }
  }

  // Whether `p` is a layer this one computes: a 1x1 kernel at stride 1 without padding.
  static bool takes(const cv::dnn::LayerParams& p) {
    if (!fromTensorflowImporter(p)) return false;
    const cv::Mat& w = p.blobs[0];
    if (w.size[2] != 1 || w.size[3] != 1 || w.size[0] != p.get<int>("num_output", 0)) return false;
    for (const char* name : {"stride", "stride_h", "stride_w"})
      if (intParam(p, name, "", 1) != 1) return false;
    for (const char* name : {"pad", "pad_h", "pad_w", "pad_t", "pad_l", "pad_b", "pad_r"})
      if (intParam(p, name, "", 0) != 0) return false;
    return true;
  }

  bool getMemoryShapes(const std::vector<cv::dnn::MatShape>& inputs, int, std::vector<cv::dnn::MatShape>& outputs,
                       std::vector<cv::dnn::MatShape>&) const override {
    CV_Assert(inputs.size() == 1 && inputs[0].size() == 4);
    const int filters = blobs[0].size[0], perFilter = blobs[0].size[1];
    CV_Assert(inputs[0][1] > 0 && inputs[0][1] % perFilter == 0 && filters % (inputs[0][1] / perFilter) == 0);
    outputs.assign(1, cv::dnn::MatShape{inputs[0][0], filters, inputs[0][2], inputs[0][3]});
    return false;
  }

  void compute(const cv::Mat& in, cv::Mat& out) const override {
    pointwise(in, blobs[0], bias_, out, activations(), *tilesFor(PointwiseCode::Best));
  }

 private:
  std::vector<float> bias_;
};

}  // namespace

cv::Ptr<cv::dnn::Layer> pointwiseLayerFor(cv::dnn::LayerParams& p) {
  if (!PointwiseLayer::takes(p)) return {};
  return cv::makePtr<PointwiseLayer>(p);
}

cv::Mat pointwiseConvolution(const cv::Mat& input, const cv::Mat& weights, const cv::Mat& bias, PointwiseCode code) {
  const Tiles* tiles = tilesFor(code);
  if (!tiles) return {};
  CV_Assert(input.dims == 4 && input.type() == CV_32F && input.isContinuous() && weights.dims == 4 &&
            weights.type() == CV_32F && weights.isContinuous() && weights.size[2] == 1 && weights.size[3] == 1 &&
            input.size[1] % weights.size[1] == 0 && weights.size[0] % (input.size[1] / weights.size[1]) == 0);
  std::vector<float> b(weights.size[0], 0.f);
  if (!bias.empty()) {
    const cv::Mat row = bias.reshape(1, 1);
    CV_Assert(static_cast<int>(row.total()) == weights.size[0] && row.type() == CV_32F);
    std::copy(row.ptr<float>(), row.ptr<float>() + row.total(), b.begin());
  }
  const int shape[] = {input.size[0], weights.size[0], input.size[2], input.size[3]};
  cv::Mat out(4, shape, CV_32F);
  pointwise(input, weights, b, out, {}, *tiles);
  return out;
}

}  // namespace at
