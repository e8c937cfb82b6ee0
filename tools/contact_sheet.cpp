// contact_sheet: one picture of a result, for the README and for looking at a run: the target's
// photos and the source motion in the top row, frames of the output video below, each labelled.
// Usage: contact_sheet -o SHEET.jpg --video OUT.mp4 [--photo IMG]... [--motion IMG] [--frames N]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace {

constexpr int kRowHeight = 300;
constexpr int kGap = 6;

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "contact_sheet: error: %s\n", what.c_str());
  std::exit(1);
}

// Scaled to the row's height, with its label in the top-left corner.
cv::Mat tile(const cv::Mat& image, const std::string& label) {
  cv::Mat t;
  cv::resize(image, t, cv::Size(std::max(1, image.cols * kRowHeight / image.rows), kRowHeight), 0, 0, cv::INTER_AREA);
  int base = 0;
  const cv::Size text = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &base);
  cv::rectangle(t, cv::Rect(0, 0, text.width + 10, text.height + base + 8), cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(t, label, cv::Point(5, text.height + 4), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return t;
}

// Tiles side by side with a gap, on a white strip `width` wide.
cv::Mat row(const std::vector<cv::Mat>& tiles, int width) {
  cv::Mat r(kRowHeight, width, CV_8UC3, cv::Scalar(255, 255, 255));
  int x = 0;
  for (const cv::Mat& t : tiles) {
    const int w = std::min(t.cols, width - x);
    if (w <= 0) break;
    t(cv::Rect(0, 0, w, kRowHeight)).copyTo(r(cv::Rect(x, 0, w, kRowHeight)));
    x += t.cols + kGap;
  }
  return r;
}

int rowWidth(const std::vector<cv::Mat>& tiles) {
  int w = 0;
  for (const cv::Mat& t : tiles) w += t.cols + kGap;
  return std::max(0, w - kGap);
}

}  // namespace

int main(int argc, char** argv) {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  std::string out, video;
  std::vector<std::string> photos;
  std::string motion;
  int frames = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) fail(a + " needs a value");
    const std::string v = argv[++i];
    if (a == "-o") out = v;
    else if (a == "--video") video = v;
    else if (a == "--photo") photos.push_back(v);
    else if (a == "--motion") motion = v;
    else if (a == "--frames") frames = std::clamp(std::atoi(v.c_str()), 1, 12);
    else fail("unknown option " + a);
  }
  if (out.empty() || video.empty()) fail("usage: contact_sheet -o SHEET.jpg --video OUT.mp4 [--photo IMG]... [--motion IMG] [--frames N]");

  std::vector<cv::Mat> top, bottom;
  for (std::size_t i = 0; i < photos.size(); ++i) {
    const cv::Mat p = cv::imread(photos[i], cv::IMREAD_COLOR);
    if (p.empty()) fail(photos[i] + ": not an image");
    top.push_back(tile(p, "photo " + std::to_string(i + 1)));
  }
  if (!motion.empty()) {
    const cv::Mat m = cv::imread(motion, cv::IMREAD_COLOR);
    if (m.empty()) fail(motion + ": not an image");
    top.push_back(tile(m, "source motion"));
  }
  cv::VideoCapture capture(video);
  std::vector<cv::Mat> all;
  for (cv::Mat f; capture.read(f);) all.push_back(f.clone());
  if (all.empty()) fail(video + ": no frames could be read");
  for (int k = 0; k < frames; ++k) {
    const std::size_t index = frames == 1 ? 0 : (all.size() - 1) * k / (frames - 1);
    bottom.push_back(tile(all[index], "output " + std::to_string(index)));
  }
  const int width = std::max(rowWidth(top), rowWidth(bottom));
  std::vector<cv::Mat> rows;
  if (!top.empty()) rows.push_back(row(top, width));
  rows.push_back(row(bottom, width));
  cv::Mat sheet(static_cast<int>(rows.size()) * (kRowHeight + kGap) - kGap, width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t r = 0; r < rows.size(); ++r) rows[r].copyTo(sheet(cv::Rect(0, static_cast<int>(r) * (kRowHeight + kGap), width, kRowHeight)));
  if (width > 1600) cv::resize(sheet, sheet, cv::Size(), 1600.0 / width, 1600.0 / width, cv::INTER_AREA);
  if (!cv::imwrite(out, sheet, {cv::IMWRITE_JPEG_QUALITY, 85})) fail(out + ": cannot write");
  std::printf("wrote %s (%dx%d)\n", out.c_str(), sheet.cols, sheet.rows);
  return 0;
}
