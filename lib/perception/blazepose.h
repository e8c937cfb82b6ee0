// BlazePose through OpenCV's DNN module (models converted from tfjs at build time, see
// tools/models/): a person detector with MediaPipe's SSD anchors, the landmark model on a
// rotated square region of interest, and a tracker that follows the person from frame to frame
// the way MediaPipe does (the next region from the last landmarks, re-detection when the
// model's pose flag drops), with One-Euro smoothing. Images are RGB (CV_8UC3).
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "perception/one_euro.h"

namespace at {

constexpr int kBlazePoseLandmarks = 33;

// A square region of the frame, turned so that the person in it stands upright.
struct RegionOfInterest {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // pixels
  double size = 0;                                  // side, pixels
  double rotation = 0;                              // radians; the crop's up is (sin r, -cos r) in the frame
  // Frame pixels -> crop pixels for a crop of `side` pixels (2x3, for cv::warpAffine).
  cv::Mat toCrop(int side) const;
};

struct PoseDetection {
  double score = 0;                           // 0..1
  cv::Rect2d box;                             // frame pixels
  std::array<Eigen::Vector2d, 4> keypoints;   // frame pixels; 0: hips centre, 1: above the head (scale, rotation)
  RegionOfInterest region() const;            // MediaPipe's: centred at the hips, twice their distance to 1, x1.25
};

struct PoseLandmarks {
  bool found = false;
  double poseFlag = 0;                                       // the model's "a person is here", 0..1
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> image;    // x, y frame pixels; z depth in the same pixel scale
  std::array<double, kBlazePoseLandmarks> visibility{};      // 0..1
  std::array<double, kBlazePoseLandmarks> presence{};        // 0..1
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> world;    // metres, hips-centred, x right, y down, z away (BlazePose's)
  std::array<Eigen::Vector2d, 2> alignment;                  // auxiliary points: hips centre and above the head
  RegionOfInterest region;                                   // where the model looked
  cv::Mat mask;                                              // person probability at frame size (CV_32F), if asked
  int person = 0;                                            // identity among several tracked (1, 2, ...); 0: not tracked
};

enum class BlazePoseVariant { Lite, Full, Heavy };
const char* blazePoseVariantName(BlazePoseVariant v);

// Where the converted models are: `dir`/blazepose-{lite,full,heavy}.pb, blazepose-detector.pb.
// A converted model (tools/models) read into cv::dnn, with our depthwise layer; throws InputError
// naming the file when it is missing ("WHAT not found") or not a graph cv::dnn reads.
cv::dnn::Net loadModelNet(const std::string& path, const std::string& what);

struct BlazePoseFiles {
  std::string detector, landmarks;
  static BlazePoseFiles in(const std::string& dir, BlazePoseVariant v);
};

class PoseDetector {
 public:
  explicit PoseDetector(const std::string& path);  // throws InputError naming the file
  // The most likely person (non-maximum suppression keeps the best), or nothing below `minScore`.
  std::optional<PoseDetection> detect(const cv::Mat& rgb, double minScore = 0.5);
  // Every person at `minScore` or more, best first (overlapping boxes are one person).
  std::vector<PoseDetection> detectAll(const cv::Mat& rgb, double minScore = 0.5);

 private:
  std::vector<PoseDetection> detectIn(const cv::Mat& rgb, double minScore);  // one letterboxed view
  cv::dnn::Net net_;
  std::vector<std::string> outputs_;
  std::vector<Eigen::Vector2d> anchors_;  // normalised centres, in the model's output order
};

class PoseLandmarker {
 public:
  explicit PoseLandmarker(const std::string& path);  // throws InputError naming the file
  PoseLandmarks run(const cv::Mat& rgb, const RegionOfInterest& region, bool withMask = false);

 private:
  cv::dnn::Net net_;
  std::vector<std::string> outputs_;
  std::vector<std::string> outputsWithoutMask_;  // the mask's decoder is not run unless asked for (a third of the time)
};

struct PoseTrackerOptions {
  double minDetectionScore = 0.5;
  double minPoseFlag = 0.5;      // below: the person is lost, detect again
  bool smoothing = true;         // One-Euro on image and world landmarks
  OneEuroSettings imageFilter{0.05, 80.0, 1.0};   // min cutoff (Hz), beta, derivative cutoff for pixels / frame size
  OneEuroSettings worldFilter{0.1, 40.0, 1.0};
  bool mask = false;
};

// Detect once, then track (MediaPipe's scheme). reset() forgets the person and the filters.
class PoseTracker {
 public:
  PoseTracker(const BlazePoseFiles& files, const PoseTrackerOptions& options = {});
  // `seconds`: the frame's time, for the filters (frames must come in order).
  PoseLandmarks process(const cv::Mat& rgb, double seconds);
  void reset();
  int detections() const { return detections_; }

 private:
  PoseDetector detector_;
  PoseLandmarker landmarker_;
  PoseTrackerOptions options_;
  std::optional<RegionOfInterest> next_;
  std::vector<OneEuroFilter> filters_;
  int detections_ = 0;
};

// The region the next frame should look at, from this frame's landmarks (MediaPipe: the
// auxiliary alignment points, 1.25 x twice their distance).
RegionOfInterest regionFromLandmarks(const PoseLandmarks& l);

}  // namespace at
