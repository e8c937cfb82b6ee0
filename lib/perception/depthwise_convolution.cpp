#include "perception/depthwise_convolution.h"

#include <algorithm>
#include <mutex>
#include <string>
#include <vector>

#include "perception/convolution_layer.h"
#include "perception/pointwise_convolution.h"

namespace at {

namespace {

// One channel of K x K taps over a plane already padded (rows of `pitch` floats): each output
// value sums its taps in registers; with K fixed the taps unroll and the loop along the row is
// vectorised.
template <int K>
inline __attribute__((always_inline)) void convolvePadded(const float* padded, int pitch, const float* kernel,
                                                          float bias, int strideY, int strideX, float* out,
                                                          int outHeight, int outWidth) {
  float w[K * K];
  std::copy(kernel, kernel + K * K, w);
  for (int y = 0; y < outHeight; ++y) {
    const float* top = padded + static_cast<size_t>(y) * strideY * pitch;
    float* o = out + static_cast<size_t>(y) * outWidth;
    if (strideX == 1) {
      for (int x = 0; x < outWidth; ++x) {
        float acc = bias;
        for (int ky = 0; ky < K; ++ky)
          for (int kx = 0; kx < K; ++kx) acc += w[ky * K + kx] * top[ky * pitch + x + kx];
        o[x] = acc;
      }
    } else {
      for (int x = 0; x < outWidth; ++x) {
        float acc = bias;
        for (int ky = 0; ky < K; ++ky)
          for (int kx = 0; kx < K; ++kx) acc += w[ky * K + kx] * top[ky * pitch + x * strideX + kx];
        o[x] = acc;
      }
    }
  }
}

// The same with a column stride of 2 over a plane split by column parity: each padded row holds
// its even columns, then (from `half` on) its odd ones. Output x's taps are then contiguous in
// both halves, and the row loop vectorises as at stride 1 (gathering every other value does not).
template <int K>
inline __attribute__((always_inline)) void convolveSplit(const float* padded, int pitch, int half, const float* kernel,
                                                         float bias, int strideY, float* out, int outHeight,
                                                         int outWidth) {
  float w[K * K];
  std::copy(kernel, kernel + K * K, w);
  for (int y = 0; y < outHeight; ++y) {
    const float* top = padded + static_cast<size_t>(y) * strideY * pitch;
    float* o = out + static_cast<size_t>(y) * outWidth;
    for (int x = 0; x < outWidth; ++x) {
      // The taps summed in the order of convolvePadded's: the same values to the last bit.
      float acc = bias;
      for (int ky = 0; ky < K; ++ky) {
        const float* even = top + ky * pitch;
        const float* odd = even + half;
        for (int kx = 0; kx < K; ++kx) acc += w[ky * K + kx] * ((kx & 1) ? odd[x + kx / 2] : even[x + kx / 2]);
      }
      o[x] = acc;
    }
  }
}

// On x86-64 each kernel size is compiled for AVX-512, AVX2 and the baseline, and the loader picks
// one for the processor it runs on (AVX-512 does sixteen outputs of a row at once).
#if defined(__x86_64__) && defined(__GNUC__)
#define AT_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define AT_CLONES
#endif
#define AT_CONVOLVE_K(K)                                                                                        \
  AT_CLONES void convolvePadded##K(const float* padded, int pitch, const float* kernel, float bias, int strideY, \
                                   int strideX, float* out, int outHeight, int outWidth) {                      \
    convolvePadded<K>(padded, pitch, kernel, bias, strideY, strideX, out, outHeight, outWidth);                 \
  }
#define AT_CONVOLVE_SPLIT_K(K)                                                                               \
  AT_CLONES void convolveSplit##K(const float* padded, int pitch, int half, const float* kernel, float bias,   \
                                  int strideY, float* out, int outHeight, int outWidth) {                      \
    convolveSplit<K>(padded, pitch, half, kernel, bias, strideY, out, outHeight, outWidth);                    \
  }
AT_CONVOLVE_K(3)
AT_CONVOLVE_K(5)
AT_CONVOLVE_K(7)
AT_CONVOLVE_SPLIT_K(3)
AT_CONVOLVE_SPLIT_K(5)
AT_CONVOLVE_SPLIT_K(7)
#undef AT_CONVOLVE_K
#undef AT_CONVOLVE_SPLIT_K

// Any other kernel: the same sums, not unrolled.
void convolvePadded(const float* padded, int pitch, const float* kernel, int kh, int kw, float bias, int strideY,
                    int strideX, float* out, int outHeight, int outWidth) {
  for (int y = 0; y < outHeight; ++y)
    for (int x = 0; x < outWidth; ++x) {
      const float* at = padded + static_cast<size_t>(y) * strideY * pitch + x * strideX;
      float acc = bias;
      for (int ky = 0; ky < kh; ++ky)
        for (int kx = 0; kx < kw; ++kx) acc += kernel[ky * kw + kx] * at[ky * pitch + kx];
      out[static_cast<size_t>(y) * outWidth + x] = acc;
    }
}

// One channel at a column stride of 2: copied into a zero border with its columns split by
// parity (see convolveSplit), then convolved.
void convolveSplitPlane(const float* in, int height, int width, const float* kernel, int k, float bias, int strideY,
                        int padTop, int padLeft, float* out, int outHeight, int outWidth, int rows, int pitch,
                        std::vector<float>& buffer) {
  const int half = (pitch + 1) / 2, splitPitch = 2 * half;
  buffer.assign(static_cast<size_t>(rows) * splitPitch, 0.f);
  for (int y = 0; y < height; ++y) {
    float* even = buffer.data() + static_cast<size_t>(y + padTop) * splitPitch;
    float* odd = even + half;
    const float* row = in + static_cast<size_t>(y) * width;
    // Input column x lands at padded column x + padLeft: the even ones first, then the odd.
    const int firstEven = padLeft & 1, firstOdd = 1 - firstEven;
    const int evens = (width - firstEven + 1) / 2, odds = (width - firstOdd + 1) / 2;
    float* evenAt = even + (firstEven + padLeft) / 2;
    float* oddAt = odd + (firstOdd + padLeft) / 2;
    for (int i = 0; i < evens; ++i) evenAt[i] = row[firstEven + 2 * i];
    for (int i = 0; i < odds; ++i) oddAt[i] = row[firstOdd + 2 * i];
  }
  if (k == 3)
    convolveSplit3(buffer.data(), splitPitch, half, kernel, bias, strideY, out, outHeight, outWidth);
  else if (k == 5)
    convolveSplit5(buffer.data(), splitPitch, half, kernel, bias, strideY, out, outHeight, outWidth);
  else
    convolveSplit7(buffer.data(), splitPitch, half, kernel, bias, strideY, out, outHeight, outWidth);
}

// One channel: copied into a zero border (so no tap needs a bounds test), then convolved.
void convolvePlane(const float* in, int height, int width, const float* kernel, int kh, int kw, float bias,
                   int strideY, int strideX, int padTop, int padLeft, float* out, int outHeight, int outWidth,
                   std::vector<float>& buffer) {
  const int rows = std::max(height + padTop, (outHeight - 1) * strideY + kh);
  const int pitch = std::max(width + padLeft, (outWidth - 1) * strideX + kw);
  if (strideX == 2 && kh == kw && (kw == 3 || kw == 5 || kw == 7)) {
    convolveSplitPlane(in, height, width, kernel, kw, bias, strideY, padTop, padLeft, out, outHeight, outWidth, rows,
                       pitch, buffer);
    return;
  }
  buffer.resize(static_cast<size_t>(rows) * pitch);
  // Only the border is zeroed: the plane's own values overwrite the rest.
  float* b = buffer.data();
  std::fill(b, b + static_cast<size_t>(padTop) * pitch, 0.f);
  for (int y = 0; y < height; ++y) {
    float* row = b + static_cast<size_t>(y + padTop) * pitch;
    std::fill(row, row + padLeft, 0.f);
    std::copy(in + static_cast<size_t>(y) * width, in + static_cast<size_t>(y + 1) * width, row + padLeft);
    std::fill(row + padLeft + width, row + pitch, 0.f);
  }
  std::fill(b + static_cast<size_t>(height + padTop) * pitch, b + static_cast<size_t>(rows) * pitch, 0.f);
  if (kh == 3 && kw == 3)
    convolvePadded3(buffer.data(), pitch, kernel, bias, strideY, strideX, out, outHeight, outWidth);
  else if (kh == 5 && kw == 5)
    convolvePadded5(buffer.data(), pitch, kernel, bias, strideY, strideX, out, outHeight, outWidth);
  else if (kh == 7 && kw == 7)
    convolvePadded7(buffer.data(), pitch, kernel, bias, strideY, strideX, out, outHeight, outWidth);
  else
    convolvePadded(buffer.data(), pitch, kernel, kh, kw, bias, strideY, strideX, out, outHeight, outWidth);
}

class DepthwiseLayer : public OwnConvolutionLayer {
 public:
  explicit DepthwiseLayer(const cv::dnn::LayerParams& p) : OwnConvolutionLayer(p, "DepthwiseConvolution") {
    kh_ = blobs[0].size[2], kw_ = blobs[0].size[3];
    strideY_ = intParam(p, "stride_h", "stride", 1), strideX_ = intParam(p, "stride_w", "stride", 1);
    padMode_ = p.get<std::string>("pad_mode", "");
    padTop_ = intParam(p, "pad_t", "pad_h", intParam(p, "pad", "", 0));
    padLeft_ = intParam(p, "pad_l", "pad_w", intParam(p, "pad", "", 0));
    padBottom_ = intParam(p, "pad_b", "pad_h", intParam(p, "pad", "", 0));
    padRight_ = intParam(p, "pad_r", "pad_w", intParam(p, "pad", "", 0));
    if (blobs.size() > 1) bias_ = blobs[1].reshape(1, 1);
  }

  // Whether `p` is a layer this one computes: depthwise (one input channel a filter, as many
  // filters as outputs, one or more a channel), a kernel of 3x3 or more, no dilation. OpenCV's 3x3 path is not slow,
  // but this one is faster still on BlazePose's small planes (61 against 67 ms for the detector).
  static bool takes(const cv::dnn::LayerParams& p) {
    if (!fromTensorflowImporter(p)) return false;
    const cv::Mat& w = p.blobs[0];
    if (w.size[1] != 1 || w.size[0] != p.get<int>("num_output", 0)) return false;
    if (std::max(w.size[2], w.size[3]) < 3) return false;
    return intParam(p, "dilation_h", "dilation", 1) == 1 && intParam(p, "dilation_w", "dilation", 1) == 1;
  }

  bool getMemoryShapes(const std::vector<cv::dnn::MatShape>& inputs, int, std::vector<cv::dnn::MatShape>& outputs,
                       std::vector<cv::dnn::MatShape>&) const override {
    CV_Assert(inputs.size() == 1 && inputs[0].size() == 4);
    // Each input channel feeds `multiplier` filters in a row (TF's depth multiplier; 1 for a
    // plain depthwise layer).
    const int filters = blobs[0].size[0];
    CV_Assert(inputs[0][1] > 0 && filters % inputs[0][1] == 0);
    int top, left, bottom, right;
    pads(inputs[0][2], inputs[0][3], top, left, bottom, right);
    outputs.assign(1, cv::dnn::MatShape{inputs[0][0], filters, outSize(inputs[0][2], kh_, strideY_, top, bottom),
                                        outSize(inputs[0][3], kw_, strideX_, left, right)});
    return false;
  }

  void compute(const cv::Mat& in, cv::Mat& out) const override {
    int top, left, bottom, right;
    pads(in.size[2], in.size[3], top, left, bottom, right);
    run(in, blobs[0], bias_, strideY_, strideX_, top, left, out, activations());
  }

  static void run(const cv::Mat& in, const cv::Mat& weights, const cv::Mat& bias, int strideY, int strideX, int top,
                  int left, cv::Mat& out, const Activations& activations = {}) {
    const int channels = in.size[1], height = in.size[2], width = in.size[3], filters = out.size[1];
    const int multiplier = filters / channels;
    const int outHeight = out.size[2], outWidth = out.size[3], kh = weights.size[2], kw = weights.size[3];
    const float* src = in.ptr<float>();
    const float* w = weights.ptr<float>();
    float* dst = out.ptr<float>();
    const size_t plane = static_cast<size_t>(height) * width, outPlane = static_cast<size_t>(outHeight) * outWidth;
    cv::parallel_for_(cv::Range(0, in.size[0] * filters), [&](const cv::Range& r) {
      std::vector<float> buffer;
      for (int i = r.start; i < r.end; ++i) {
        const int n = i / filters, c = i % filters;
        convolvePlane(src + (static_cast<size_t>(n) * channels + c / multiplier) * plane, height, width,
                      w + static_cast<size_t>(c) * kh * kw, kh, kw, bias.empty() ? 0.f : bias.at<float>(c), strideY,
                      strideX, top, left, dst + i * outPlane, outHeight, outWidth, buffer);
        float* p = dst + i * outPlane;
        for (const auto& activation : activations)
          activation->forwardSlice(p, p, static_cast<int>(outPlane), outPlane, c, c + 1);
      }
    });
  }

 private:
  static int outSize(int in, int k, int stride, int before, int after) { return (in + before + after - k) / stride + 1; }
  // The padding for an input of this size: given, none (VALID), or SAME's (the output is the
  // input divided by the stride, rounded up; the odd pixel of padding goes after, as in TF).
  void pads(int height, int width, int& top, int& left, int& bottom, int& right) const {
    top = padTop_, left = padLeft_, bottom = padBottom_, right = padRight_;
    if (padMode_ == "VALID") top = left = bottom = right = 0;
    if (padMode_ == "SAME") {
      const int totalY = std::max(0, ((height + strideY_ - 1) / strideY_ - 1) * strideY_ + kh_ - height);
      const int totalX = std::max(0, ((width + strideX_ - 1) / strideX_ - 1) * strideX_ + kw_ - width);
      top = totalY / 2, bottom = totalY - top, left = totalX / 2, right = totalX - left;
    }
  }
  int kh_, kw_, strideY_, strideX_, padTop_, padLeft_, padBottom_, padRight_;
  std::string padMode_;
  cv::Mat bias_;
};

cv::Ptr<cv::dnn::Layer> createConvolution(cv::dnn::LayerParams& p) {
  if (DepthwiseLayer::takes(p)) return cv::makePtr<DepthwiseLayer>(p);
  if (cv::Ptr<cv::dnn::Layer> pointwise = pointwiseLayerFor(p)) return pointwise;
  return cv::dnn::ConvolutionLayer::create(p);
}

}  // namespace

void useFastConvolutionLayers() {
  static std::once_flag once;
  std::call_once(once, [] { cv::dnn::LayerFactory::registerLayer("Convolution", createConvolution); });
}

cv::Mat depthwiseConvolution(const cv::Mat& input, const cv::Mat& weights, const cv::Mat& bias, int strideY,
                             int strideX, int padTop, int padLeft, int outHeight, int outWidth) {
  CV_Assert(input.dims == 4 && input.type() == CV_32F && weights.dims == 4 && weights.size[1] == 1 &&
            weights.size[0] % input.size[1] == 0);
  const int shape[] = {input.size[0], weights.size[0], outHeight, outWidth};
  cv::Mat out(4, shape, CV_32F);
  DepthwiseLayer::run(input, weights, bias.empty() ? bias : bias.reshape(1, 1), strideY, strideX, padTop, padLeft, out);
  return out;
}

}  // namespace at
