// A depthwise convolution layer for cv::dnn. OpenCV 4.6 (Debian 12) has a fast path for 3x3
// depthwise kernels only; the 5x5 ones that BlazePose's detector and landmark models are built of
// go through its general im2row and matrix product, a channel at a time (42 of the detector's
// 100 ms). Installed in cv::dnn's layer factory as "Convolution", it takes the depthwise layers
// with a kernel of 3x3 or more (on BlazePose's small planes it beats OpenCV's 3x3 path too) and
// hands every other convolution to OpenCV's own.
#pragma once

#include <opencv2/core.hpp>

namespace at {

// Installs this layer and the pointwise one (perception/pointwise_convolution.h) for every net
// read afterwards, once per process; safe to call again.
void useFastConvolutionLayers();

// The convolution itself, for tests: `input` NCHW (CV_32F), `weights` F x 1 x kh x kw (F a
// multiple of the channels; filter f reads channel f / (F / C)), `bias` F values or empty,
// padding before the first row and column.
cv::Mat depthwiseConvolution(const cv::Mat& input, const cv::Mat& weights, const cv::Mat& bias, int strideY,
                             int strideX, int padTop, int padLeft, int outHeight, int outWidth);

}  // namespace at
