#include "perception/person_matter.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace at {

namespace {

// The recurrent states: channels and the input's divisor, r1 (1/2) to r4 (1/16).
constexpr int kStateChannels[4] = {16, 20, 40, 64};
constexpr int kStateDivisor[4] = {2, 4, 8, 16};
const char* const kPrefix = "StatefulPartitionedCall/matting_network_wrapper/StatefulPartitionedCall/";
const char* const kStateLayers[4] = {"recurrent_decoder/upsampling_block_2/conv_gru_3/add",
                                     "recurrent_decoder/upsampling_block_1/conv_gru_2/add",
                                     "recurrent_decoder/upsampling_block/conv_gru_1/add",
                                     "recurrent_decoder/bottleneck_block/conv_gru/add"};

}  // namespace

cv::Mat keepThePerson(const cv::Mat& alpha, const cv::Mat& person, double reach) {
  CV_Assert(alpha.type() == CV_32F && person.type() == CV_32F && alpha.size() == person.size());
  const cv::Mat his = person > 0.5;
  if (cv::countNonZero(his) == 0) return cv::Mat::zeros(alpha.size(), CV_32F);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(alpha > 0.5, labels, stats, centroids, 8, CV_32S);
  std::vector<int> covered(n, 0);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* h = his.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x] > 0 && h[x]) ++covered[l[x]];
  }
  std::vector<uchar> keep(n, 0);
  for (int k = 1; k < n; ++k) keep[k] = covered[k] >= 0.25 * stats.at<int>(k, cv::CC_STAT_AREA) ? 255 : 0;
  cv::Mat kept(alpha.size(), CV_8U);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* k = kept.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x) k[x] = keep[l[x]];
  }
  // The soft edge around a kept piece stays with it; a dropped piece's goes with it.
  const int grow = 2 * std::max(1, static_cast<int>(std::lround(0.25 * reach))) + 1;
  cv::dilate(kept, kept, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(grow, grow)));
  cv::Mat distance;
  cv::distanceTransform(his == 0, distance, cv::DIST_L2, 3);
  kept &= distance <= reach;
  cv::Mat out = cv::Mat::zeros(alpha.size(), CV_32F);
  alpha.copyTo(out, kept);
  return out;
}

cv::Mat personsPart(const cv::Mat& alpha, const cv::Mat& person, double reach) {
  cv::Mat out = keepThePerson(alpha, person, reach);
  // A part of the person's mask wider than twice the reach that the matte left out is a part it
  // missed, not an edge it drew tighter: the mask stands there.
  const int side = 2 * static_cast<int>(std::ceil(reach)) + 1;
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(side, side));
  cv::Mat missed;
  cv::morphologyEx((person > 0.5) & (out < 0.5), missed, cv::MORPH_OPEN, disc);
  if (cv::countNonZero(missed)) {
    cv::dilate(missed, missed, disc);
    const cv::Mat restored = cv::max(out, person);
    restored.copyTo(out, missed);
  }
  return out;
}

PersonMatter::PersonMatter(const std::string& path) : net_(loadModelNet(path, "matting model")) {
  const std::vector<std::string> unconnected = net_.getUnconnectedOutLayersNames();
  if (unconnected.size() != 1) throw InputError(path, 0, "not the matting model: it has " + std::to_string(unconnected.size()) + " outputs, not 1");
  outputs_ = unconnected;
  for (const char* s : kStateLayers) {
    const std::string name = std::string(kPrefix) + s;
    if (net_.getLayerId(name) < 0) throw InputError(path, 0, "not the matting model: no layer " + name);
    outputs_.push_back(name);
  }
  reset();
}

void PersonMatter::reset() {
  for (int k = 0; k < 4; ++k) {
    const int side = kInputSize / kStateDivisor[k];
    state_[k] = cv::Mat(std::vector<int>{1, kStateChannels[k], side, side}, CV_32F, cv::Scalar(0));
  }
  last_ = RegionOfInterest{};
}

RegionOfInterest PersonMatter::cropOf(const RegionOfInterest& region) {
  RegionOfInterest r = region;
  r.size *= 1.15;
  return r;
}

cv::Mat PersonMatter::alphaInCrop(const cv::Mat& rgb, const RegionOfInterest& crop) {
  // The states hold the crop's content at its place: a crop that jumps (a new person, a cut) or
  // turns makes them wrong, so they start afresh.
  if (last_.size > 0 && ((crop.centre - last_.centre).norm() > 0.25 * last_.size ||
                         std::abs(std::log(crop.size / last_.size)) > 0.25 ||
                         std::abs(std::remainder(crop.rotation - last_.rotation, 2 * M_PI)) > 0.35))
    reset();
  last_ = crop;
  cv::Mat pixels;
  cv::warpAffine(rgb, pixels, crop.toCrop(kInputSize), cv::Size(kInputSize, kInputSize), cv::INTER_AREA, cv::BORDER_REPLICATE);
  net_.setInput(cv::dnn::blobFromImage(pixels, 1.0 / 255, cv::Size(), cv::Scalar(), false, false), "src");
  for (int k = 0; k < 4; ++k) net_.setInput(state_[k], "r" + std::to_string(k + 1) + "i");
  std::vector<cv::Mat> out;
  net_.forward(out, outputs_);
  if (out.size() != 5 || out[0].dims != 4 || out[0].size[1] != 4 || out[0].size[2] != kInputSize ||
      out[0].size[3] != kInputSize)
    throw std::runtime_error("the matting model gave an output that is not 4 x " + std::to_string(kInputSize) + "^2");
  for (int k = 0; k < 4; ++k) state_[k] = out[k + 1].clone();
  // Channels 0-2 are the foreground's correction, 3 the alpha (before its clamp).
  const cv::Mat alpha(kInputSize, kInputSize, CV_32F, out[0].ptr<float>(0, 3));
  return cv::min(cv::max(alpha, 0.0), 1.0);
}

cv::Mat PersonMatter::matte(const cv::Mat& rgb, const RegionOfInterest& region, const cv::Mat& person) {
  CV_Assert(rgb.type() == CV_8UC3);
  if (region.size < 4) return cv::Mat::zeros(rgb.size(), CV_32F);
  const RegionOfInterest crop = cropOf(region);
  const cv::Mat toCrop = crop.toCrop(kInputSize);
  cv::Mat alpha = alphaInCrop(rgb, crop);
  if (!person.empty()) {
    // His part, worked out in the crop (its pixels are few): what BlazePose's mask marks, and
    // the parts of it the matte can miss whole (a face blurred for privacy, a hand against a
    // skin-coloured wall).
    CV_Assert(person.type() == CV_32F && person.size() == rgb.size());
    cv::Mat his;
    cv::warpAffine(person, his, toCrop, alpha.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    alpha = personsPart(alpha, his, kReach * region.size * kInputSize / crop.size);
  }
  cv::Mat mask;
  cv::warpAffine(alpha, mask, toCrop, rgb.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
  return mask;
}

cv::Mat PersonMatter::matteStill(const cv::Mat& rgb, const RegionOfInterest& region, const cv::Mat& person, int passes) {
  reset();
  if (region.size >= 4)
    for (int i = 1; i < passes; ++i) alphaInCrop(rgb, cropOf(region));  // the states settling
  return matte(rgb, region, person);
}

}  // namespace at
