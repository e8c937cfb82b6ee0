// The background plate: the room without the person. From one photo the person's place is
// inpainted; from several frames of a fixed camera each pixel is the median of the frames in which
// nobody covers it. The second is the truth the first is judged by (tools/bench/plate_bench).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace at {

// OpenCV's inpainting methods: cv::inpaint's Telea and Navier-Stokes (diffusion from the hole's
// edge), xphoto's shift-map (patches moved in from elsewhere in the image) and frequency-selective
// reconstruction (FSR, its fast variant); and our exemplar-based completion (patch_inpaint.h:
// patches matched coarse to fine with the gradients, voted into the hole).
enum class PlateInpaint { Telea, NavierStokes, ShiftMap, FsrFast, Exemplar };
const char* plateInpaintName(PlateInpaint m);
// The method the plates are made with where the learned completion's network is not there
// (learned_inpaint.h, which the target step uses where it is): of these, the one with the lowest
// error against the revealed background on Pose2Sim's three cameras (plate_bench: mean absolute
// error 29.1 / 27.9 / 25.1 for Telea, 29.5 / 26.6 / 26.5 for Navier-Stokes; shift-map 38.3 / 35.9
// and FSR 38.2 / 29.6 on the first two, at 10-60 times the time). The patch methods copy texture
// from elsewhere in the room into a hole as tall as a person, and copy the wrong texture;
// diffusion blurs but stays near.
constexpr PlateInpaint kPlateInpaint = PlateInpaint::Telea;

// `rgb` (8-bit, 3 channels) with the pixels where `hole` (8-bit, non-zero) is set filled in. Only
// the hole's box grown by half its size is worked on, so the time follows the hole, not the frame.
cv::Mat inpaintPlate(const cv::Mat& rgb, const cv::Mat& hole, PlateInpaint method = kPlateInpaint);

// A photo of the empty scene made into the photo's plate: AKAZE features of the two matched
// (Lowe's ratio test) away from the person, a homography by RANSAC, the empty photo warped onto
// the photo and its colours matched to the photo's room (per channel, gain and offset over the
// room both show), put in behind the person (his mask grown) with a feathered seam. Whatever the
// warped photo does not reach behind him is inpainted. Throws InputError naming `emptyPath` when
// the two do not show one place (too few features agree) or the alignment is not a plausible
// view of the photo's scene; warns when the sizes or orientations differ or the rooms differ
// after the match (a moved chair, other light).
struct EmptyPlate {
  cv::Mat plate;                       // RGB, the photo's size
  int matches = 0, inliers = 0;        // features matched, and agreeing with the homography
  double roomDifference = 0;           // mean absolute difference from the photo's room after the match, 0-255
  cv::Mat homography;                  // empty photo pixels -> photo pixels
  std::vector<std::string> warnings;
};
EmptyPlate plateFromEmptyPhoto(const cv::Mat& photo, const cv::Mat& person, const cv::Mat& empty, const std::string& emptyPath);
// Fewer matches agreeing than this: not one place.
constexpr int kMinPlateInliers = 40;

// The background of a fixed camera's frames: per pixel and channel the median of the frames whose
// `covered` mask (8-bit, non-zero: a person there) is clear there. `seen` (8-bit) is set where at
// least `minFrames` frames were clear; elsewhere the plate is 0.
struct MedianBackground {
  cv::Mat plate;
  cv::Mat seen;
};
MedianBackground medianBackground(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& covered,
                                  int minFrames = 3);

// The frames of a video kept for its median background, with bounded memory: every frame while
// there is room, then every second one, every fourth..., so the kept frames spread over the whole
// video whatever its length (at most `capacity`, 16 by default: about 130 MB at 1080x1920).
class BackgroundSamples {
 public:
  explicit BackgroundSamples(int capacity = 16);
  // A frame (8-bit RGB) and where the person is in it (8-bit, non-zero: covered, margin included).
  void add(const cv::Mat& rgb, const cv::Mat& covered);
  int size() const { return static_cast<int>(frames_.size()); }
  // The median background of the kept frames (see medianBackground).
  MedianBackground median(int minFrames = 3) const;
  // How far the kept frames stray from one another where the person covers neither: the median
  // over consecutive kept frames of their mean absolute difference (0..255). A fixed camera gives
  // the video's noise (a few levels); a moving one, the room's texture moved.
  double stray() const;

 private:
  int capacity_;
  long offered_ = 0;
  long stride_ = 1;
  std::vector<cv::Mat> frames_, covered_;
};
// Above this stray the frames are not of a fixed camera, and no median is taken.
constexpr double kMovingCameraStray = 12.0;

}  // namespace at
