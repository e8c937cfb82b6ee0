// What our two convolution layers for cv::dnn (depthwise_convolution, pointwise_convolution) share:
// how they read the TensorFlow importer's parameters, the activations OpenCV fuses into them, and
// the forward call around their own arithmetic. Internal to lib/perception.
#pragma once

#include <string>
#include <vector>

#include <opencv2/dnn.hpp>
// OpenCV's layer header names parameters its empty default bodies do not use.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#include <opencv2/dnn/all_layers.hpp>
#pragma GCC diagnostic pop

namespace at {

using Activations = std::vector<cv::Ptr<cv::dnn::ActivationLayer>>;

// An integer parameter: `name`, else `fallback` (if not empty), else `value`.
inline int intParam(const cv::dnn::LayerParams& p, const std::string& name, const std::string& fallback, int value) {
  if (p.has(name)) return p.get<int>(name);
  if (!fallback.empty() && p.has(fallback)) return p.get<int>(fallback);
  return value;
}

// Whether `p` holds a float kernel and the TensorFlow importer's parameters, one number each (the
// ONNX importer's are lists: a network read from ONNX keeps OpenCV's own layers).
inline bool fromTensorflowImporter(const cv::dnn::LayerParams& p) {
  if (p.blobs.empty() || p.blobs[0].dims != 4 || p.blobs[0].type() != CV_32F || !p.blobs[0].isContinuous())
    return false;
  for (const char* name : {"stride", "pad", "dilation"})
    if (p.has(name) && p.get(name).size() != 1) return false;
  const std::string mode = p.get<std::string>("pad_mode", "");
  return mode.empty() || mode == "SAME" || mode == "VALID";
}

class OwnConvolutionLayer : public cv::dnn::Layer {
 public:
  // `type` is not "Convolution": OpenCV fuses into those as its own class.
  OwnConvolutionLayer(const cv::dnn::LayerParams& p, const char* layerType) : Layer(p) {
    setParamsFrom(p);
    type = layerType;
  }

  // The activations that follow (ReLU, ReLU6; MobileNetV3's hard sigmoid in RVM is three: add 3,
  // ReLU6, divide by 6) are applied to each plane or tile as it is made, in their order, as
  // OpenCV's convolution does, instead of as passes of their own. OpenCV offers them one at a time.
  bool setActivation(const cv::Ptr<cv::dnn::ActivationLayer>& layer) override {
    if (layer.empty()) {
      activations_.clear();
      return false;
    }
    activations_.push_back(layer);
    return true;
  }

  void forward(cv::InputArrayOfArrays inputsArr, cv::OutputArrayOfArrays outputsArr,
               cv::OutputArrayOfArrays internalsArr) override {
    if (inputsArr.depth() == CV_16S) {  // half precision: OpenCV converts and calls us in float
      forward_fallback(inputsArr, outputsArr, internalsArr);
      return;
    }
    std::vector<cv::Mat> inputs, outputs;
    inputsArr.getMatVector(inputs);
    outputsArr.getMatVector(outputs);
    compute(inputs[0], outputs[0]);
  }

 protected:
  // The layer's own arithmetic, activations included: `in` NCHW float, `out` as getMemoryShapes said.
  virtual void compute(const cv::Mat& in, cv::Mat& out) const = 0;
  const Activations& activations() const { return activations_; }

 private:
  Activations activations_;
};

}  // namespace at
