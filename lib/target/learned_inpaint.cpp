#include "target/learned_inpaint.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <opencv2/dnn/layer.details.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "perception/depthwise_convolution.h"
#include "target/plate.h"

namespace at {

namespace {

// A fixed map (1x1xHxW, the generator's noise at each resolution) added to every channel: the
// broadcast cv::dnn 4.6's Eltwise does not do. tools/models/convert_migan names these AtAddMap.
class AddMapLayer : public cv::dnn::Layer {
 public:
  explicit AddMapLayer(const cv::dnn::LayerParams& p) : Layer(p) { setParamsFrom(p); }
  static cv::Ptr<cv::dnn::Layer> create(cv::dnn::LayerParams& p) { return cv::makePtr<AddMapLayer>(p); }
  bool getMemoryShapes(const std::vector<cv::dnn::MatShape>& in, int, std::vector<cv::dnn::MatShape>& out,
                       std::vector<cv::dnn::MatShape>&) const override {
    out.assign(1, in.at(0));
    return false;
  }
  void forward(cv::InputArrayOfArrays inputs, cv::OutputArrayOfArrays outputs, cv::OutputArrayOfArrays) override {
    std::vector<cv::Mat> in, out;
    inputs.getMatVector(in);
    outputs.getMatVector(out);
    // The importer gives a constant input to a layer of ours as its blob.
    const cv::Mat& map = blobs.at(0);
    const cv::Mat& x = in[0];
    const int channels = x.size[1];
    const std::size_t plane = static_cast<std::size_t>(x.size[2]) * x.size[3];
    if (x.dims != 4 || x.size[0] != 1 || map.total() != plane) CV_Error(cv::Error::StsBadArg, "AtAddMap: a 1xCxHxW input and an HxW map");
    const float* m = map.ptr<float>();
    cv::parallel_for_(cv::Range(0, channels), [&](const cv::Range& r) {
      for (int c = r.start; c < r.end; ++c) {
        const float* a = x.ptr<float>(0, c);
        float* b = out[0].ptr<float>(0, c);
        for (std::size_t i = 0; i < plane; ++i) b[i] = a[i] + m[i];
      }
    });
  }
};

}  // namespace

LearnedInpainter::LearnedInpainter(const std::string& path) {
  if (!std::ifstream(path).good())
    throw InputError(path, 0, "inpainting network not found (scripts/setup fetches MI-GAN and the build converts it)");
  static std::once_flag once;
  std::call_once(once, [] { cv::dnn::LayerFactory::registerLayer("AtAddMap", AddMapLayer::create); });
  useFastConvolutionLayers();  // its 3x3 depthwise layers, as BlazePose's
  try {
    net_ = cv::dnn::readNetFromONNX(path);
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, std::string("not the inpainting network cv::dnn can read: ") + e.what());
  }
  if (net_.empty() || net_.getUnconnectedOutLayersNames().size() != 1)
    throw InputError(path, 0, "not the inpainting network (tools/models/convert_migan makes it)");
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
}

cv::Rect LearnedInpainter::contextOf(const cv::Rect& hole, const cv::Size& frame) {
  // Square where the picture allows: the hole's larger side and half as much again, a quarter of
  // it each way. More context (the side doubled) gave the network less resolution for the same
  // hole and, on the snow of the COCO skier, a pale blob of its own in the fill.
  const int side = 3 * std::max(hole.width, hole.height) / 2;
  const cv::Point centre(hole.x + hole.width / 2, hole.y + hole.height / 2);
  cv::Rect r(centre.x - side / 2, centre.y - side / 2, side, side);
  r.x = std::clamp(r.x, 0, std::max(0, frame.width - r.width));
  r.y = std::clamp(r.y, 0, std::max(0, frame.height - r.height));
  return r & cv::Rect(0, 0, frame.width, frame.height);
}

cv::Mat LearnedInpainter::inpaint(const cv::Mat& rgb, const cv::Mat& holeIn) {
  if (rgb.type() != CV_8UC3 || holeIn.type() != CV_8U || rgb.size() != holeIn.size())
    throw std::invalid_argument("LearnedInpainter: an 8-bit RGB image and an 8-bit hole of its size");
  const cv::Mat hole = holeIn > 0;
  const cv::Rect box = cv::boundingRect(hole);
  if (box.empty()) return rgb.clone();
  const cv::Rect crop = contextOf(box, rgb.size());
  const cv::Size side(kInputSize, kInputSize);
  cv::Mat picture, mask;
  cv::resize(rgb(crop), picture, side, 0, 0, cv::INTER_AREA);
  // A network pixel any of whose picture pixels is in the hole is in it: the person never shows.
  cv::resize(hole(crop), mask, side, 0, 0, cv::INTER_AREA);
  cv::Mat known;
  cv::Mat clear = mask == 0;
  clear.convertTo(known, CV_32F, 1.0 / 255);
  // The input: the known pixels' mask minus a half, then the picture in -1..1, zero in the hole.
  cv::Mat blob(std::vector<int>{1, 4, kInputSize, kInputSize}, CV_32F);
  const auto plane = [&](int c) { return cv::Mat(kInputSize, kInputSize, CV_32F, blob.ptr<float>(0, c)); };
  cv::Mat p0 = plane(0);
  cv::subtract(known, 0.5, p0);
  std::vector<cv::Mat> channels;
  picture.convertTo(picture, CV_32FC3, 2.0 / 255, -1.0);
  cv::split(picture, channels);
  for (int c = 0; c < 3; ++c) {
    cv::Mat p = plane(c + 1);
    cv::multiply(channels[c], known, p);
  }
  net_.setInput(blob);
  const cv::Mat out = net_.forward();
  if (out.dims != 4 || out.size[1] != 3 || out.size[2] != kInputSize || out.size[3] != kInputSize)
    throw std::runtime_error("the inpainting network gave no 3x512x512 picture");
  std::vector<cv::Mat> made;
  for (int c = 0; c < 3; ++c) made.push_back(cv::Mat(kInputSize, kInputSize, CV_32F, const_cast<float*>(out.ptr<float>(0, c))));
  cv::Mat filled;
  cv::merge(made, filled);
  filled.convertTo(filled, CV_8UC3, 127.5, 127.5);
  cv::resize(filled, filled, crop.size(), 0, 0, cv::INTER_CUBIC);
  // Into the hole, and blended over two network pixels beyond its edge (as the export's own paste
  // back blurs its mask), so that no seam shows where the scaled picture meets the photo's.
  const double ramp = 2 * std::max(1.0, std::max(crop.width, crop.height) / static_cast<double>(kInputSize));
  cv::Mat distance, weight;
  cv::distanceTransform(hole(crop) == 0, distance, cv::DIST_L2, 3);
  weight = 1.0 - distance / ramp;
  cv::max(weight, 0.0, weight);
  cv::Mat out8 = rgb.clone();
  cv::Mat region = out8(crop), a, b;
  region.convertTo(a, CV_32FC3);
  filled.convertTo(b, CV_32FC3);
  cv::Mat w3;
  cv::merge(std::vector<cv::Mat>{weight, weight, weight}, w3);
  cv::Mat blended = a.mul(cv::Scalar::all(1.0) - w3) + b.mul(w3);
  blended.convertTo(region, CV_8UC3);
  return out8;
}

}  // namespace at

namespace at {

PlateFiller::PlateFiller(const std::string& network) {
  if (network.empty()) return;
  try {
    learned_ = std::make_unique<LearnedInpainter>(network);
  } catch (const std::exception& e) {
    warning_ = std::string(e.what()) + "; the plate is inpainted by Telea's method, which smears the room into the hole";
  }
}

PlateFiller::~PlateFiller() = default;

const char* PlateFiller::method() const { return learned_ ? "learned completion, MI-GAN" : plateInpaintName(kPlateInpaint); }

cv::Mat PlateFiller::fill(const cv::Mat& rgb, const cv::Mat& hole) {
  return learned_ ? learned_->inpaint(rgb, hole) : inpaintPlate(rgb, hole);
}

}  // namespace at
