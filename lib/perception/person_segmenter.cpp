#include "perception/person_segmenter.h"


#include <opencv2/imgproc.hpp>


namespace at {

namespace {
constexpr int kSegmenterSize = 256;
}

PersonSegmenter::PersonSegmenter(const std::string& path) : net_(loadModelNet(path, "segmentation model")) {}

cv::Mat PersonSegmenter::segment(const cv::Mat& rgb, const RegionOfInterest& region) {
  if (region.size < 4) return cv::Mat::zeros(rgb.size(), CV_32F);
  const cv::Mat toCrop = region.toCrop(kSegmenterSize);
  cv::Mat crop;
  cv::warpAffine(rgb, crop, toCrop, cv::Size(kSegmenterSize, kSegmenterSize), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  net_.setInput(cv::dnn::blobFromImage(crop, 1.0 / 255, cv::Size(), cv::Scalar(), false, false));
  cv::Mat out = net_.forward();
  // NHWC with one channel or NCHW with one plane: the same 256x256 values either way.
  if (out.total() != static_cast<size_t>(kSegmenterSize * kSegmenterSize))
    throw std::runtime_error("the segmenter gave " + std::to_string(out.total()) + " values, not 256x256");
  const cv::Mat probability(kSegmenterSize, kSegmenterSize, CV_32F, out.ptr<float>());
  cv::Mat mask;
  cv::warpAffine(probability, mask, toCrop, rgb.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
  return mask;
}

}  // namespace at
