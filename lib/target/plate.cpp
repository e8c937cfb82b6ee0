#include "target/plate.h"

#include <algorithm>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/xphoto/inpainting.hpp>

namespace at {

const char* plateInpaintName(PlateInpaint m) {
  switch (m) {
    case PlateInpaint::Telea: return "telea";
    case PlateInpaint::NavierStokes: return "navier-stokes";
    case PlateInpaint::ShiftMap: return "shift-map";
    case PlateInpaint::FsrFast: return "fsr-fast";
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

}  // namespace at
