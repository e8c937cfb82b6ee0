// MediaPipe's selfie segmenter (the general model, 256x256, converted like BlazePose) run on
// BlazePose's region of interest, so that a whole-body person fills its input as a selfie does:
// a second person mask beside BlazePose's own, from a network trained on masks alone.
#pragma once

#include <string>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "perception/blazepose.h"

namespace at {

class PersonSegmenter {
 public:
  explicit PersonSegmenter(const std::string& path);  // throws InputError naming the file
  // The person's probability (CV_32F, 0..1) at the frame's size; 0 outside the region.
  cv::Mat segment(const cv::Mat& rgb, const RegionOfInterest& region);
  static std::string fileIn(const std::string& dir) { return dir + "/selfie.pb"; }

 private:
  cv::dnn::Net net_;
};

}  // namespace at
