// Benchmark of the background plate from one photo: for each calibrated Pose2Sim camera, frame 0's
// person (BlazePose's mask, grown as the target step grows it) is inpainted away by each of
// OpenCV's methods, and judged against the true background there: the median of frames 1-99 in
// which the man does not cover the pixel (where he moved away from where he stood in frame 0).
// Prints, per camera and method, the mean absolute error (0-255) and PSNR over the revealed part
// of the hole, the grey images' SSIM and gradient error there, the detail (the plate's gradient
// magnitude as a share of the truth's: a smear's is small), and the time; then the learned
// completion (MI-GAN, lib/target/learned_inpaint.h) where the build converted its network, which
// the plates use. kPlateInpaint (lib/target/plate.h) is the method without it.
// Usage: plate_bench [OUT_DIR]   (data: $ACTIONTRANSFER_DATA, models: $ACTIONTRANSFER_POSE_MODELS;
//        OUT_DIR: each camera's truth and plates as JPEG, to look at)
#include "bench_main.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualityssim.hpp>
#include <opencv2/videoio.hpp>

#include "perception/blazepose.h"
#include "target/learned_inpaint.h"
#include "target/plate.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

const at::PlateInpaint kMethods[] = {at::PlateInpaint::Telea, at::PlateInpaint::NavierStokes, at::PlateInpaint::ShiftMap,
                                     at::PlateInpaint::FsrFast, at::PlateInpaint::Exemplar};

// The grey image's gradient (Sobel, per pixel level), x and y.
cv::Mat greyGradient(const cv::Mat& rgb) {
  cv::Mat grey, gx, gy, g;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  cv::Sobel(grey, gx, CV_32F, 1, 0, 3, 0.25);
  cv::Sobel(grey, gy, CV_32F, 0, 1, 3, 0.25);
  cv::merge(std::vector<cv::Mat>{gx, gy}, g);
  return g;
}

}  // namespace

int benchMain(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  const std::string data = benchEnv("ACTIONTRANSFER_DATA", AT_DEFAULT_DATA);
  const std::string models = benchEnv("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS);
  const std::string out = argc > 1 ? argv[1] : "";
  std::map<std::string, double> errorSum;
  // MI-GAN (lib/target/learned_inpaint.h), where the build converted it.
  std::unique_ptr<at::LearnedInpainter> learned;
  try {
    learned = std::make_unique<at::LearnedInpainter>(at::LearnedInpainter::fileIn(models));
  } catch (const std::exception& e) {
    std::printf("no learned completion: %s\n", e.what());
  }
  std::printf("plates from frame 0 against the background later frames reveal (Pose2Sim)\n");
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    const std::string video = data + "/multiview/pose2sim_single/videos/" + cam + ".mp4";
    cv::VideoCapture capture(video);
    if (!capture.isOpened()) throw std::runtime_error(video + ": cannot be read");
    at::PoseTrackerOptions o;
    o.mask = true;
    o.smoothing = false;
    at::PoseTracker tracker(at::BlazePoseFiles::in(models, at::BlazePoseVariant::Full), o);
    const cv::Mat grow = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21));
    // Only the hole's neighbourhood is kept of the later frames: the truth is taken there.
    std::vector<cv::Mat> crops, covered;
    cv::Mat bgr, hole, first;
    cv::Rect region;
    for (int i = 0; capture.read(bgr); ++i) {
      cv::Mat rgb;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      const at::PoseLandmarks l = tracker.process(rgb, i / 60.0);
      if (!l.found) {
        if (i == 0) throw std::runtime_error(video + ": nobody in frame 0");
        continue;
      }
      cv::Mat person = l.mask > 0.5;
      cv::dilate(person, person, grow);  // the person's edge and shadow are not background
      if (i == 0) {
        first = rgb, hole = person;
        const cv::Rect b = cv::boundingRect(hole);
        region = (b + cv::Point(-b.width / 2, -b.height / 2) + cv::Size(b.width, b.height)) &
                 cv::Rect(0, 0, rgb.cols, rgb.rows);
        continue;
      }
      crops.push_back(rgb(region).clone()), covered.push_back(person(region).clone());
    }
    if (first.empty()) throw std::runtime_error(video + ": no frames");
    const at::MedianBackground truth = at::medianBackground(crops, covered, 5);
    const cv::Mat judged = hole(region) & truth.seen;
    const int n = cv::countNonZero(judged);
    std::printf("  %s: hole %d px, revealed by later frames %d px (%.0f%%), from %zu frames\n", cam,
                cv::countNonZero(hole), n, 100.0 * n / std::max(1, cv::countNonZero(hole)), crops.size());
    if (n < 100) continue;
    if (!out.empty()) {
      cv::Mat show;
      cv::cvtColor(truth.plate, show, cv::COLOR_RGB2BGR);
      cv::imwrite(out + "/" + cam + "_truth.jpg", show);
    }
    const auto judge = [&](const std::string& name, const cv::Mat& plate, double seconds) {
      cv::Mat diff;
      cv::absdiff(plate(region), truth.plate, diff);
      diff.convertTo(diff, CV_32F);
      cv::Mat judged3;
      cv::cvtColor(judged, judged3, cv::COLOR_GRAY2RGB);
      judged3.convertTo(judged3, CV_32F, 1.0 / 255);
      const cv::Mat d = diff.mul(judged3);
      const cv::Scalar abs = cv::sum(d), sq = cv::sum(d.mul(d));
      const double mae = (abs[0] + abs[1] + abs[2]) / (3.0 * n), mse = (sq[0] + sq[1] + sq[2]) / (3.0 * n);
      errorSum[name] += mae;
      // Structure, which a smear lacks and MAE does not see: SSIM of the grey images, and how far
      // the gradients are from the truth's (a smear's error is the truth's own edges; edges carried
      // on across the hole where the room's run come nearer).
      cv::Mat plateGrey, truthGrey, ssimMap;
      cv::cvtColor(plate(region), plateGrey, cv::COLOR_RGB2GRAY);
      cv::cvtColor(truth.plate, truthGrey, cv::COLOR_RGB2GRAY);
      cv::quality::QualitySSIM::compute(truthGrey, plateGrey, ssimMap);
      const double ssim = cv::mean(ssimMap, judged)[0];
      cv::Mat gd;
      const cv::Mat pg = greyGradient(plate(region)), tg = greyGradient(truth.plate);
      cv::absdiff(pg, tg, gd);
      const cv::Scalar g = cv::mean(gd, judged);
      // Detail: the plate's gradient there as a share of the truth's (a smear's is small).
      const auto magnitude = [&](const cv::Mat& xy) {
        std::vector<cv::Mat> c;
        cv::split(xy, c);
        cv::Mat m;
        cv::magnitude(c[0], c[1], m);
        return cv::mean(m, judged)[0];
      };
      const double detail = magnitude(pg) / std::max(1e-9, magnitude(tg));
      std::printf("    %-14s mean abs error %5.1f, PSNR %5.2f dB, SSIM %.3f, gradient error %.2f, detail %.2f, %6.2f s\n",
                  name.c_str(), mae, 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-9)), ssim, g[0] + g[1], detail, seconds);
      if (!out.empty()) {
        cv::Mat show;
        cv::cvtColor(plate(region), show, cv::COLOR_RGB2BGR);
        cv::imwrite(out + "/" + cam + "_" + name + ".jpg", show);
      }
    };
    for (at::PlateInpaint m : kMethods) {
      const auto t = Clock::now();
      const cv::Mat plate = at::inpaintPlate(first, hole, m);
      judge(at::plateInpaintName(m), plate, since(t));
    }
    if (learned) {
      const auto t = Clock::now();
      const cv::Mat plate = learned->inpaint(first, hole);
      judge("learned", plate, since(t));
    }
  }
  std::string best = at::plateInpaintName(kMethods[0]);
  for (const auto& [m, e] : errorSum)
    if (e < errorSum[best]) best = m;
  std::printf("lowest error over the cameras: %s (the plates use %s, %s where its network is)\n", best.c_str(),
              at::plateInpaintName(at::kPlateInpaint), learned ? "learned" : "the learned completion");
  return 0;
}
