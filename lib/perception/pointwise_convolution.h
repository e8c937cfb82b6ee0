// A pointwise (1x1) convolution layer for cv::dnn. BlazePose's models are mostly depthwise layers
// followed by 1x1 convolutions; OpenCV 4.6's path for those was more than half of each model's time
// (41 GFLOP/s on one core of the development VM). This one keeps a block of 8 output channels by
// 32 pixels in registers while it runs through the input channels (on AVX-512; 4 by 16 on AVX2):
// 1.1 to 3.6 times as fast as OpenCV's on the models' shapes with AVX-512, about as fast with
// AVX2. Installed with the depthwise layer (useFastConvolutionLayers), it takes the 1x1
// convolutions of stride 1 without padding that the TensorFlow importer makes, grouped or not.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

namespace at {

// The layer for `p` if it is one this layer computes, else an empty pointer.
cv::Ptr<cv::dnn::Layer> pointwiseLayerFor(cv::dnn::LayerParams& p);

// Which of the layer's code paths computes: the best this processor runs (what the layer uses), or
// one of them by name, so that a test on one machine can compare them all.
enum class PointwiseCode { Best, Avx512, Avx2, Baseline };

// The convolution itself, for tests: `input` NCHW (CV_32F), `weights` F x (C / groups) x 1 x 1
// (filter f reads the channels of group f / (F / groups)), `bias` F values or empty. Each value is
// the bias plus the products in the order of the input channels, each rounded (no fused
// multiply-add), with every code path. An empty result where this processor cannot run `code`.
cv::Mat pointwiseConvolution(const cv::Mat& input, const cv::Mat& weights, const cv::Mat& bias,
                             PointwiseCode code = PointwiseCode::Best);

}  // namespace at
