// The depthwise and pointwise convolution layers installed in cv::dnn
// (lib/perception/depthwise_convolution, pointwise_convolution) against OpenCV's own: single layers
// of every kernel, stride and padding the importers make, fused activations (one, and the three of a
// hard sigmoid), a depth multiplier, grouped 1x1 kernels, the convolutions they leave to OpenCV, and
// the BlazePose detector and landmark models whole. OpenCV's results are taken first: once
// installed, the layers serve every net the process reads afterwards.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/dnn.hpp>

#include "perception/blazepose.h"
#include "perception/depthwise_convolution.h"
#include "perception/pointwise_convolution.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {

struct Case {
  std::string what;
  cv::dnn::LayerParams params;
  int channels, height, width;
  bool relu6 = false;
  bool hardSigmoid = false;  // MobileNetV3's (RVM's): add 3, ReLU6, divide by 6, three layers fused
};

cv::dnn::LayerParams convolution(int outputs, int inputsPerFilter, int k, int stride, const std::string& padding,
                                 bool bias) {
  cv::dnn::LayerParams p;
  p.type = "Convolution";
  p.name = "conv";
  p.set("kernel_size", k);
  p.set("num_output", outputs);
  p.set("stride", stride);
  if (padding == "SAME" || padding == "VALID") p.set("pad_mode", padding);
  else p.set("pad", std::stoi(padding));
  p.set("bias_term", bias);
  const int shape[] = {outputs, inputsPerFilter, k, k};
  cv::Mat w(4, shape, CV_32F);
  cv::randu(w, -1, 1);
  p.blobs.push_back(w);
  if (bias) {
    cv::Mat b(outputs, 1, CV_32F);
    cv::randu(b, -1, 1);
    p.blobs.push_back(b);
  }
  return p;
}

std::vector<Case> cases() {
  std::vector<Case> c;
  for (int k : {3, 5, 7})
    for (int stride : {1, 2})
      for (const std::string& padding : std::vector<std::string>{"SAME", "VALID", std::to_string(k / 2)})
        for (int size : {7, 28, 33}) {
          Case one{"k" + std::to_string(k) + " stride " + std::to_string(stride) + " pad " + padding + " " +
                       std::to_string(size) + "x" + std::to_string(size + 3),
                   convolution(24, 1, k, stride, padding, size != 7), 24, size, size + 3};
          c.push_back(one);
        }
  Case relu{"k5 with ReLU6 after it", convolution(16, 1, 5, 1, "SAME", true), 16, 20, 20, true};
  c.push_back(relu);
  // A depth multiplier: each of 12 channels feeds two filters in a row.
  c.push_back({"k5, two filters a channel", convolution(24, 1, 5, 2, "2", true), 12, 15, 15});
  Case hard{"k5 with a hard sigmoid after it", convolution(16, 1, 5, 2, "SAME", true), 16, 20, 20};
  hard.hardSigmoid = true;
  c.push_back(hard);
  // Not depthwise nor 1x1: OpenCV's own computes it (8 filters of all 3 channels).
  c.push_back({"a full 3x3 convolution", convolution(8, 3, 3, 1, "1", true), 3, 16, 16});
  // 1x1: the pointwise layer. Planes of 32 pixels a run and ends of 16, 8, 4 and single pixels;
  // filters 8 at a time and the rest one by one; groups (a 1x1 depthwise kernel is 12 groups of one).
  c.push_back({"1x1, 24 of 8 channels, 33x33", convolution(24, 8, 1, 1, "SAME", true), 8, 33, 33});
  c.push_back({"1x1, 13 of 40 channels, 5x5, no bias", convolution(13, 40, 1, 1, "VALID", false), 40, 5, 5});
  c.push_back({"1x1, 192 of 96 channels, 1x1", convolution(192, 96, 1, 1, "0", true), 96, 1, 1});
  c.push_back({"1x1, two groups of 8 filters of 4 channels", convolution(16, 4, 1, 1, "SAME", true), 8, 7, 9});
  c.push_back({"a 1x1 depthwise kernel", convolution(12, 1, 1, 1, "SAME", true), 12, 9, 9});
  Case relu1{"1x1 with ReLU6 after it", convolution(32, 16, 1, 1, "SAME", true), 16, 19, 19, true};
  c.push_back(relu1);
  Case hard1{"1x1 with a hard sigmoid after it", convolution(40, 24, 1, 1, "SAME", true), 24, 1, 1};
  hard1.hardSigmoid = true;
  c.push_back(hard1);
  // Strided: OpenCV's own.
  c.push_back({"1x1 at stride 2", convolution(16, 8, 1, 2, "SAME", true), 8, 12, 12});
  return c;
}

cv::Mat run(const Case& c, const cv::Mat& input) {
  cv::dnn::Net net;
  cv::dnn::LayerParams p = c.params;
  net.addLayerToPrev(p.name, p.type, p);
  if (c.relu6) {
    cv::dnn::LayerParams r;
    r.set("min_value", 0.f);
    r.set("max_value", 6.f);
    net.addLayerToPrev("relu6", "ReLU6", r);
  }
  if (c.hardSigmoid) {
    cv::dnn::LayerParams add, relu6, divide;
    add.set("shift", 3.f);
    relu6.set("min_value", 0.f);
    relu6.set("max_value", 6.f);
    divide.set("scale", 1.f / 6);
    net.addLayerToPrev("add", "Power", add);
    net.addLayerToPrev("relu6", "ReLU6", relu6);
    net.addLayerToPrev("divide", "Power", divide);
  }
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setInput(input);
  return net.forward().clone();
}

std::vector<cv::Mat> runModel(const std::string& path, int side) {
  cv::dnn::Net net = cv::dnn::readNetFromTensorflow(path);
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  cv::Mat input(side, side, CV_8UC3);
  cv::theRNG().state = 7;
  cv::randu(input, 0, 255);
  net.setInput(cv::dnn::blobFromImage(input, 2.0 / 255, cv::Size(), cv::Scalar(127.5, 127.5, 127.5)));
  std::vector<cv::Mat> out;
  net.forward(out, net.getUnconnectedOutLayersNames());
  for (cv::Mat& m : out) m = m.clone();
  return out;
}

// Alike to `tolerance` of the larger's range (and of 1): the sums are taken in another order, so
// the last bits differ; a layer keeps that to a few units in a million, forty layers to a thousandth.
void expectClose(const cv::Mat& a, const cv::Mat& b, const std::string& what, double tolerance = 1e-5) {
  ASSERT_EQ(a.dims, b.dims) << what;
  for (int d = 0; d < a.dims; ++d) ASSERT_EQ(a.size[d], b.size[d]) << what << ", dimension " << d;
  const double scale = std::max(1.0, cv::norm(a, cv::NORM_INF));
  EXPECT_LT(cv::norm(a, b, cv::NORM_INF), tolerance * scale) << what;
}

}  // namespace

TEST(ConvolutionLayers, MatchOpenCVsOwnOnEveryShapeAndThePoseModelsWhole) {
  const std::vector<Case> all = cases();
  std::vector<cv::Mat> inputs, theirs;
  for (const Case& c : all) {
    const int shape[] = {1, c.channels, c.height, c.width};
    cv::Mat input(4, shape, CV_32F);
    cv::randu(input, -4, 4);
    inputs.push_back(input);
    theirs.push_back(run(c, input));
  }
  const bool models = fileExists(testPoseModelDir() + "/blazepose-detector.pb") &&
                      fileExists(testPoseModelDir() + "/blazepose-lite.pb");
  std::vector<cv::Mat> detector, landmarks;
  if (models) {
    detector = runModel(testPoseModelDir() + "/blazepose-detector.pb", 224);
    landmarks = runModel(testPoseModelDir() + "/blazepose-lite.pb", 256);
  }

  useFastConvolutionLayers();
  for (size_t i = 0; i < all.size(); ++i) expectClose(theirs[i], run(all[i], inputs[i]), all[i].what);
  // The layers really are ours where they should be: the functions agree with the layers.
  const Case& k5 = all[3 * 3 * 2 + 1];  // k5, stride 1, SAME, 28 wide
  ASSERT_EQ(k5.params.get<int>("kernel_size"), 5);
  cv::Mat bias = k5.params.blobs[1];
  expectClose(theirs[3 * 3 * 2 + 1],
              depthwiseConvolution(inputs[3 * 3 * 2 + 1], k5.params.blobs[0], bias, 1, 1, 2, 2, 28, 31), "the function");
  const auto pointwise = std::find_if(all.begin(), all.end(), [](const Case& c) { return c.what == "1x1, 24 of 8 channels, 33x33"; });
  ASSERT_NE(pointwise, all.end());
  const size_t i1x1 = pointwise - all.begin();
  const cv::Mat ours = run(*pointwise, inputs[i1x1]);
  EXPECT_EQ(cv::norm(ours, pointwiseConvolution(inputs[i1x1], pointwise->params.blobs[0], pointwise->params.blobs[1]),
                     cv::NORM_INF), 0)
      << "the net's 1x1 layer is not the pointwise one";
  EXPECT_GT(cv::norm(ours, theirs[i1x1], cv::NORM_INF), 0) << "OpenCV's layer sums in another order; the same bits mean the same layer";

  if (!models) GTEST_SKIP() << "no converted pose models in " << testPoseModelDir() << " (scripts/setup fetches them)";
  const std::vector<cv::Mat> detector2 = runModel(testPoseModelDir() + "/blazepose-detector.pb", 224);
  const std::vector<cv::Mat> landmarks2 = runModel(testPoseModelDir() + "/blazepose-lite.pb", 256);
  ASSERT_EQ(detector.size(), detector2.size());
  ASSERT_EQ(landmarks.size(), landmarks2.size());
  // Two kinds of layer that sum in another order than OpenCV's, eighty of them in a row: within a
  // hundredth of each output's range (measured on this machine: the lite model's landmarks 0.0013
  // pixel apart, its mask 0.0044 at most; a wrong layer moves them by tenths and more).
  for (size_t i = 0; i < detector.size(); ++i) expectClose(detector[i], detector2[i], "detector output " + std::to_string(i), 1e-2);
  for (size_t i = 0; i < landmarks.size(); ++i)
    expectClose(landmarks[i], landmarks2[i], "lite landmark output " + std::to_string(i), 1e-2);
}

// The same bits as plain float arithmetic (each tap's product rounded, then added, in the kernel's
// order) on every shape, whatever the processor: a contracted multiply-add rounds once instead of
// twice, and where some of the layer's loops used it and others did not (and the AVX-512 and AVX2
// builds split a row between them differently), a value depended on its column and could depend
// on the machine, and so could the landmarks downstream.
TEST(DepthwiseConvolution, GivesPlainFloatArithmeticsBitsOnEveryShape) {
  struct Shape {
    int channels, size, k, stride;
  };
  for (const Shape& s : {Shape{24, 128, 5, 1}, Shape{33, 31, 3, 1}, Shape{16, 23, 7, 1}, Shape{64, 64, 5, 2},
                         Shape{20, 63, 3, 2}, Shape{16, 65, 7, 2}}) {
    const std::string what = std::to_string(s.channels) + "x" + std::to_string(s.size) + " k" + std::to_string(s.k) +
                             " stride " + std::to_string(s.stride);
    const int inShape[] = {1, s.channels, s.size, s.size}, wShape[] = {s.channels, 1, s.k, s.k};
    cv::Mat input(4, inShape, CV_32F), weights(4, wShape, CV_32F), bias(1, s.channels, CV_32F);
    cv::randu(input, -1, 1);
    cv::randu(weights, -1, 1);
    cv::randu(bias, -1, 1);
    const int out = (s.size + s.stride - 1) / s.stride, pad = ((out - 1) * s.stride + s.k - s.size) / 2;
    const cv::Mat got = depthwiseConvolution(input, weights, bias, s.stride, s.stride, pad, pad, out, out);
    int differ = 0;
    for (int c = 0; c < s.channels; ++c)
      for (int y = 0; y < out; ++y)
        for (int x = 0; x < out; ++x) {
          volatile float sum = bias.at<float>(c);  // volatile: each step rounded to float, never fused
          for (int ky = 0; ky < s.k; ++ky)
            for (int kx = 0; kx < s.k; ++kx) {
              const int iy = y * s.stride + ky - pad, ix = x * s.stride + kx - pad;
              const float v = iy >= 0 && iy < s.size && ix >= 0 && ix < s.size ? input.ptr<float>(0, c)[iy * s.size + ix] : 0.f;
              volatile float product = weights.ptr<float>(c)[ky * s.k + kx] * v;
              sum = sum + product;
            }
          const float want = sum;
          if (got.ptr<float>(0, c)[y * out + x] != want) ++differ;
        }
    EXPECT_EQ(differ, 0) << what << ": of " << s.channels * out * out << " values";
  }
}

// The pointwise layer the same way: each value the bias plus the products in the order of the
// input channels, each rounded, on every shape (runs of 32 pixels and the narrower ends, filters 8
// at a time and one by one, groups), with each of its code paths that this processor runs
// (AVX-512, AVX2, SSE: the same bits on any machine).
TEST(PointwiseConvolution, GivesPlainFloatArithmeticsBitsOnEveryShape) {
  struct Shape {
    int filters, channels, groups, height, width;
  };
  for (const Shape& s : {Shape{24, 8, 1, 33, 33}, Shape{13, 40, 1, 5, 5}, Shape{192, 96, 1, 1, 1},
                         Shape{16, 8, 2, 7, 9}, Shape{12, 12, 12, 9, 9}, Shape{40, 576, 1, 8, 8}}) {
    const std::string what = std::to_string(s.filters) + " of " + std::to_string(s.channels) + " channels, " +
                             std::to_string(s.groups) + " groups, " + std::to_string(s.height) + "x" + std::to_string(s.width);
    const int perFilter = s.channels / s.groups, perGroup = s.filters / s.groups, plane = s.height * s.width;
    const int inShape[] = {1, s.channels, s.height, s.width}, wShape[] = {s.filters, perFilter, 1, 1};
    cv::Mat input(4, inShape, CV_32F), weights(4, wShape, CV_32F), bias(1, s.filters, CV_32F);
    cv::randu(input, -1, 1);
    cv::randu(weights, -1, 1);
    cv::randu(bias, -1, 1);
    const std::pair<PointwiseCode, const char*> codes[] = {{PointwiseCode::Best, "the best"},
                                                           {PointwiseCode::Avx512, "AVX-512"},
                                                           {PointwiseCode::Avx2, "AVX2"},
                                                           {PointwiseCode::Baseline, "SSE"}};
    for (const auto& [code, name] : codes) {
      const cv::Mat got = pointwiseConvolution(input, weights, bias, code);
      if (got.empty() && code != PointwiseCode::Best && code != PointwiseCode::Baseline) continue;  // not this processor's
      ASSERT_EQ(got.size[1], s.filters) << what << ", " << name;
      int differ = 0;
      for (int f = 0; f < s.filters; ++f)
        for (int p = 0; p < plane; ++p) {
          volatile float sum = bias.at<float>(f);  // volatile: each step rounded to float, never fused
          for (int i = 0; i < perFilter; ++i) {
            volatile float product = weights.ptr<float>(f)[i] * input.ptr<float>(0, f / perGroup * perFilter + i)[p];
            sum = sum + product;
          }
          const float want = sum;
          if (got.ptr<float>(0, f)[p] != want) ++differ;
        }
      EXPECT_EQ(differ, 0) << what << ", " << name << ": of " << s.filters * plane << " values";
    }
  }
}
