#include "target/plate.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/xphoto/inpainting.hpp>

#include "common/error.h"
#include "target/patch_inpaint.h"

namespace at {

const char* plateInpaintName(PlateInpaint m) {
  switch (m) {
    case PlateInpaint::Telea: return "telea";
    case PlateInpaint::NavierStokes: return "navier-stokes";
    case PlateInpaint::ShiftMap: return "shift-map";
    case PlateInpaint::FsrFast: return "fsr-fast";
    case PlateInpaint::Exemplar: return "exemplar";
  }
  return "?";
}

cv::Mat inpaintPlate(const cv::Mat& rgb, const cv::Mat& hole, PlateInpaint method) {
  if (rgb.type() != CV_8UC3 || hole.type() != CV_8U || hole.size() != rgb.size())
    throw std::invalid_argument("inpaintPlate: an 8-bit RGB image and an 8-bit hole of its size are needed");
  cv::Mat out = rgb.clone();
  const cv::Rect bounds = cv::boundingRect(hole);
  if (bounds.empty()) return out;
  // The hole's box grown by half its size on every side: what the methods draw from.
  const int mx = bounds.width / 2 + 8, my = bounds.height / 2 + 8;
  const cv::Rect work = (bounds + cv::Point(-mx, -my) + cv::Size(2 * mx, 2 * my)) & cv::Rect(0, 0, rgb.cols, rgb.rows);
  const cv::Mat image = rgb(work).clone(), mask = hole(work) != 0;
  cv::Mat filled;
  switch (method) {
    case PlateInpaint::Telea: cv::inpaint(image, mask, filled, 7, cv::INPAINT_TELEA); break;
    case PlateInpaint::NavierStokes: cv::inpaint(image, mask, filled, 7, cv::INPAINT_NS); break;
    case PlateInpaint::Exemplar: filled = patchInpaint(image, mask); break;
    case PlateInpaint::ShiftMap:
    case PlateInpaint::FsrFast: {
      // xphoto's mask is the other way round (non-zero: keep), and it works in Lab for these.
      cv::Mat lab, result;
      cv::cvtColor(image, lab, cv::COLOR_RGB2Lab);
      cv::xphoto::inpaint(lab, mask == 0, result,
                          method == PlateInpaint::ShiftMap ? cv::xphoto::INPAINT_SHIFTMAP : cv::xphoto::INPAINT_FSR_FAST);
      cv::cvtColor(result, filled, cv::COLOR_Lab2RGB);
      break;
    }
  }
  filled.copyTo(out(work), mask);
  return out;
}

MedianBackground medianBackground(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& covered, int minFrames) {
  if (frames.empty() || frames.size() != covered.size())
    throw std::invalid_argument("medianBackground: as many masks as frames are needed");
  const cv::Size size = frames[0].size();
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (frames[i].type() != CV_8UC3 || frames[i].size() != size || covered[i].type() != CV_8U || covered[i].size() != size)
      throw std::invalid_argument("medianBackground: frames of one size (8-bit RGB) and 8-bit masks of that size are needed");
  MedianBackground b{cv::Mat::zeros(size, CV_8UC3), cv::Mat::zeros(size, CV_8U)};
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<uchar> values[3];
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < size.width; ++x) {
        for (auto& v : values) v.clear();
        for (std::size_t i = 0; i < frames.size(); ++i) {
          if (covered[i].at<uchar>(y, x)) continue;
          const cv::Vec3b p = frames[i].at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) values[c].push_back(p[c]);
        }
        if (static_cast<int>(values[0].size()) < minFrames) continue;
        cv::Vec3b& o = b.plate.at<cv::Vec3b>(y, x);
        for (int c = 0; c < 3; ++c) {
          auto mid = values[c].begin() + values[c].size() / 2;
          std::nth_element(values[c].begin(), mid, values[c].end());
          o[c] = *mid;
        }
        b.seen.at<uchar>(y, x) = 255;
      }
  });
  return b;
}

BackgroundSamples::BackgroundSamples(int capacity) : capacity_(capacity) {
  if (capacity < 3) throw std::invalid_argument("BackgroundSamples: at least 3 frames are needed for a median");
}

void BackgroundSamples::add(const cv::Mat& rgb, const cv::Mat& covered) {
  if (rgb.type() != CV_8UC3 || covered.type() != CV_8U || covered.size() != rgb.size())
    throw std::invalid_argument("BackgroundSamples: an 8-bit RGB frame and an 8-bit mask of its size are needed");
  if (!frames_.empty() && rgb.size() != frames_[0].size())
    throw std::invalid_argument("BackgroundSamples: the frames change size");
  if (offered_++ % stride_ != 0) return;
  if (static_cast<int>(frames_.size()) == capacity_) {
    // Full: keep every second frame and take every second one from now on.
    std::vector<cv::Mat> f, c;
    for (std::size_t i = 0; i < frames_.size(); i += 2) f.push_back(frames_[i]), c.push_back(covered_[i]);
    frames_.swap(f);
    covered_.swap(c);
    stride_ *= 2;
    if ((offered_ - 1) % stride_ != 0) return;
  }
  frames_.push_back(rgb.clone());
  covered_.push_back(covered.clone());
}

MedianBackground BackgroundSamples::median(int minFrames) const {
  if (frames_.empty()) throw std::invalid_argument("BackgroundSamples: no frames");
  return medianBackground(frames_, covered_, minFrames);
}

double BackgroundSamples::stray() const {
  std::vector<double> stray;
  for (std::size_t i = 1; i < frames_.size(); ++i) {
    const cv::Mat clear = (covered_[i] == 0) & (covered_[i - 1] == 0);
    if (cv::countNonZero(clear) == 0) continue;
    cv::Mat diff;
    cv::absdiff(frames_[i], frames_[i - 1], diff);
    const cv::Scalar m = cv::mean(diff, clear);
    stray.push_back((m[0] + m[1] + m[2]) / 3);
  }
  if (stray.empty()) return 0;
  std::nth_element(stray.begin(), stray.begin() + stray.size() / 2, stray.end());
  return stray[stray.size() / 2];
}


namespace {

std::string sizeText(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

// The grey image scaled to at most 1280 pixels on its long side (features from a phone's 12 MP
// photo are not better than from this), and the scale it was made at.
cv::Mat featureImage(const cv::Mat& rgb, double& scale) {
  scale = std::min(1.0, 1280.0 / std::max(rgb.cols, rgb.rows));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  if (scale < 1) cv::resize(grey, grey, cv::Size(), scale, scale, cv::INTER_AREA);
  return grey;
}

}  // namespace

EmptyPlate plateFromEmptyPhoto(const cv::Mat& photo, const cv::Mat& person, const cv::Mat& empty, const std::string& emptyPath) {
  if (photo.type() != CV_8UC3 || empty.type() != CV_8UC3) throw std::invalid_argument("plateFromEmptyPhoto: 8-bit RGB images");
  if (person.size() != photo.size() || person.type() != CV_8U) throw std::invalid_argument("plateFromEmptyPhoto: the person's mask at the photo's size");
  EmptyPlate out;
  if (empty.size() != photo.size())
    out.warnings.push_back(emptyPath + ": " + sizeText(empty) + ", the photo " + sizeText(photo) + "; aligned by its features");
  if ((empty.cols > empty.rows) != (photo.cols > photo.rows))
    out.warnings.push_back(emptyPath + ": " + std::string(empty.cols > empty.rows ? "landscape" : "portrait") + ", the photo " +
                           (photo.cols > photo.rows ? "landscape" : "portrait") + ": is it turned?");
  // The person and a margin are not the room: no features there.
  const int grow = 2 * std::max(5, static_cast<int>(0.02 * std::max(photo.cols, photo.rows))) + 1;
  cv::Mat hole;
  cv::dilate(person, hole, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(grow, grow)));
  double photoScale = 1, emptyScale = 1;
  const cv::Mat photoGrey = featureImage(photo, photoScale), emptyGrey = featureImage(empty, emptyScale);
  cv::Mat room;
  cv::resize(hole == 0, room, photoGrey.size(), 0, 0, cv::INTER_NEAREST);
  const cv::Ptr<cv::AKAZE> akaze = cv::AKAZE::create();
  std::vector<cv::KeyPoint> photoPoints, emptyPoints;
  cv::Mat photoDescriptors, emptyDescriptors;
  akaze->detectAndCompute(photoGrey, room, photoPoints, photoDescriptors);
  akaze->detectAndCompute(emptyGrey, cv::noArray(), emptyPoints, emptyDescriptors);
  std::vector<cv::Point2f> from, to;
  if (!photoDescriptors.empty() && !emptyDescriptors.empty()) {
    std::vector<std::vector<cv::DMatch>> knn;
    cv::BFMatcher(cv::NORM_HAMMING).knnMatch(emptyDescriptors, photoDescriptors, knn, 2);
    for (const auto& m : knn)
      if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) {
        from.push_back(emptyPoints[m[0].queryIdx].pt * (1 / emptyScale));
        to.push_back(photoPoints[m[0].trainIdx].pt * (1 / photoScale));
      }
  }
  out.matches = static_cast<int>(from.size());
  const auto notOnePlace = [&](const std::string& why) {
    throw InputError(emptyPath, 0, "not the photo's scene without the person: " + why +
                                       " (a photo of the same place from about the same spot, with nobody in it)");
  };
  if (out.matches < kMinPlateInliers)
    notOnePlace("only " + std::to_string(out.matches) + " of its features match the photo's room");
  std::vector<uchar> inlier;
  const double tolerance = 0.004 * std::max(photo.cols, photo.rows);  // 5 px on a 1280 px photo
  out.homography = cv::findHomography(from, to, cv::RANSAC, tolerance, inlier, 4000, 0.999);
  out.inliers = static_cast<int>(std::count(inlier.begin(), inlier.end(), 1));
  if (out.homography.empty() || out.inliers < kMinPlateInliers)
    notOnePlace(std::to_string(out.inliers) + " of " + std::to_string(out.matches) + " matched features agree on one view");
  // A plausible view: the empty photo's corners land as a convex quadrilateral whose area is
  // within 4x of the photo's, not folded or thrown to infinity.
  std::vector<cv::Point2f> corners = {{0, 0}, {float(empty.cols), 0}, {float(empty.cols), float(empty.rows)}, {0, float(empty.rows)}}, landed;
  cv::perspectiveTransform(corners, landed, out.homography);
  const double area = std::abs(cv::contourArea(landed)), photoArea = static_cast<double>(photo.total());
  if (!cv::isContourConvex(landed) || area < 0.25 * photoArea || area > 4 * photoArea)
    notOnePlace("its matched features put it at an impossible view of the photo");
  cv::Mat warped, reached;
  cv::warpPerspective(empty, warped, out.homography, photo.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::warpPerspective(cv::Mat(empty.size(), CV_8U, cv::Scalar(255)), reached, out.homography, photo.size(), cv::INTER_NEAREST,
                      cv::BORDER_CONSTANT, 0);
  cv::erode(reached, reached, cv::Mat(), cv::Point(-1, -1), 2);  // the warp's edge pixels are half black
  // Colours: each channel's gain and offset that give the empty photo the photo's room's mean and
  // spread where both show it (camera exposure and white balance differ between two shots).
  const cv::Mat both = reached & (hole == 0);
  if (cv::countNonZero(both) < 0.05 * photo.total()) notOnePlace("it covers too little of the photo's room");
  cv::Scalar photoMean, photoStd, emptyMean, emptyStd;
  cv::meanStdDev(photo, photoMean, photoStd, both);
  cv::meanStdDev(warped, emptyMean, emptyStd, both);
  std::vector<cv::Mat> channels;
  cv::split(warped, channels);
  for (int c = 0; c < 3; ++c) {
    const double gain = emptyStd[c] > 1 ? std::clamp(photoStd[c] / emptyStd[c], 0.5, 2.0) : 1.0;
    channels[c].convertTo(channels[c], CV_8U, gain, photoMean[c] - gain * emptyMean[c]);
  }
  cv::Mat matched;
  cv::merge(channels, matched);
  cv::Mat difference;
  cv::absdiff(matched, photo, difference);
  const cv::Scalar d = cv::mean(difference, both);
  out.roomDifference = (d[0] + d[1] + d[2]) / 3;
  if (out.roomDifference > 20)
    out.warnings.push_back(emptyPath + ": its room differs from the photo's by " + std::to_string(static_cast<int>(std::lround(out.roomDifference))) +
                           " levels after aligning and matching the colours (moved things, other light?)");
  // Behind the person: the empty scene, feathered into the photo over a few pixels.
  cv::Mat weight;
  hole.convertTo(weight, CV_32F, 1.0 / 255);
  const int feather = 2 * std::max(2, grow / 4) + 1;
  cv::GaussianBlur(weight, weight, cv::Size(feather, feather), 0);
  cv::Mat inHole;
  hole.convertTo(inHole, CV_32F, 1.0 / 255);
  weight = cv::max(weight, inHole);  // the hole itself wholly the empty scene
  cv::Mat reachedWeight;
  reached.convertTo(reachedWeight, CV_32F, 1.0 / 255);
  weight = weight.mul(reachedWeight);
  cv::Mat photoF, matchedF, w3;
  photo.convertTo(photoF, CV_32FC3);
  matched.convertTo(matchedF, CV_32FC3);
  cv::merge(std::vector<cv::Mat>{weight, weight, weight}, w3);
  cv::Mat blended = photoF.mul(cv::Scalar::all(1) - w3) + matchedF.mul(w3);
  blended.convertTo(out.plate, CV_8UC3);
  const cv::Mat unreached = (hole > 0) & (reached == 0);
  if (cv::countNonZero(unreached) > 0) out.plate = inpaintPlate(out.plate, unreached);
  return out;
}

}  // namespace at
