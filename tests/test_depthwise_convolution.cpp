// The depthwise convolution layer installed in cv::dnn (lib/perception/depthwise_convolution)
// against OpenCV's own: single layers of every kernel, stride and padding the importers make, a
// fused ReLU6, a depth multiplier, the convolutions it leaves to OpenCV, and the BlazePose detector and landmark
// models whole. OpenCV's results are taken first: once installed, the layer serves every net the
// process reads afterwards.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <opencv2/dnn.hpp>

#include "perception/blazepose.h"
#include "perception/depthwise_convolution.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {

struct Case {
  std::string what;
  cv::dnn::LayerParams params;
  int channels, height, width;
  bool relu6 = false;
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
  // Not depthwise: OpenCV's own computes them (8 filters of all 3 channels; a 1x1 kernel).
  c.push_back({"a full 3x3 convolution", convolution(8, 3, 3, 1, "1", true), 3, 16, 16});
  c.push_back({"a 1x1 depthwise kernel", convolution(12, 1, 1, 1, "SAME", true), 12, 9, 9});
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

TEST(DepthwiseConvolution, MatchesOpenCVsOwnLayerOnEveryShapeAndThePoseModelsWhole) {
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

  useFastDepthwiseConvolution();
  for (size_t i = 0; i < all.size(); ++i) expectClose(theirs[i], run(all[i], inputs[i]), all[i].what);
  // The layer really is ours where it should be: the functions agree with the layer.
  const Case& k5 = all[3 * 3 * 2 + 1];  // k5, stride 1, SAME, 28 wide
  ASSERT_EQ(k5.params.get<int>("kernel_size"), 5);
  cv::Mat bias = k5.params.blobs[1];
  expectClose(theirs[3 * 3 * 2 + 1],
              depthwiseConvolution(inputs[3 * 3 * 2 + 1], k5.params.blobs[0], bias, 1, 1, 2, 2, 28, 31), "the function");

  if (!models) GTEST_SKIP() << "no converted pose models in " << testPoseModelDir() << " (scripts/setup fetches them)";
  const std::vector<cv::Mat> detector2 = runModel(testPoseModelDir() + "/blazepose-detector.pb", 224);
  const std::vector<cv::Mat> landmarks2 = runModel(testPoseModelDir() + "/blazepose-lite.pb", 256);
  ASSERT_EQ(detector.size(), detector2.size());
  ASSERT_EQ(landmarks.size(), landmarks2.size());
  for (size_t i = 0; i < detector.size(); ++i) expectClose(detector[i], detector2[i], "detector output " + std::to_string(i), 2e-3);
  for (size_t i = 0; i < landmarks.size(); ++i)
    expectClose(landmarks[i], landmarks2[i], "lite landmark output " + std::to_string(i), 2e-3);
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
