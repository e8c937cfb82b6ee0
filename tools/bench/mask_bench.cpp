// Benchmark of the person masks the target step can use (which mask agrees best
// with the image): BlazePose's own mask, the selfie segmenter run on BlazePose's region, and the
// two joined (their mean, either, both), and Robust Video Matting's matte (its states carried
// from frame to frame): all it mattes (rvm) and the person's part of it (matte, as poseestimate
// mask=matte gives it), judged on the Pose2Sim videos against the person as the
// camera saw him: where a frame differs from the room, the median of the frames in which he does
// not cover the pixel. Judged in the person's box, where the room is known. Prints per camera and
// mask the IoU, the share of the mask that is the person (precision) and of the person the mask
// covers (recall).
// Usage: mask_bench [OUT_DIR]   (data: $ACTIONTRANSFER_DATA, models: $ACTIONTRANSFER_POSE_MODELS;
//        OUT_DIR: frame 50's truth and masks per camera as PNG, to look at)
#include "bench_main.h"

#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "perception/blazepose.h"
#include "perception/person_matter.h"
#include "perception/person_segmenter.h"
#include "target/plate.h"

namespace {

const char* const kMasks[] = {"blazepose", "selfie", "mean", "either", "both", "rvm", "matte"};

struct Counts {
  double both = 0, mask = 0, truth = 0, either = 0;
};

}  // namespace

int benchMain(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  const std::string data = benchEnv("ACTIONTRANSFER_DATA", AT_DEFAULT_DATA);
  const std::string models = benchEnv("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS);
  const std::string out = argc > 1 ? argv[1] : "";
  std::map<std::string, Counts> all;
  std::printf("person masks against the person as the camera saw him (Pose2Sim, frames at half size)\n");
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    const std::string video = data + "/multiview/pose2sim_single/videos/" + cam + ".mp4";
    cv::VideoCapture capture(video);
    if (!capture.isOpened()) throw std::runtime_error(video + ": cannot be read");
    at::PoseTrackerOptions o;
    o.mask = true;
    o.smoothing = false;
    at::PoseTracker tracker(at::BlazePoseFiles::in(models, at::BlazePoseVariant::Full), o);
    at::PersonSegmenter segmenter(at::PersonSegmenter::fileIn(models));
    at::PersonMatter matter(at::PersonMatter::fileIn(models));
    std::vector<cv::Mat> frames, covered;
    std::vector<std::map<std::string, cv::Mat>> masks;
    std::vector<cv::Rect> boxes;
    const cv::Mat grow = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31));
    cv::Mat bgr;
    for (int i = 0; capture.read(bgr); ++i) {
      cv::Mat rgb;
      cv::resize(bgr, bgr, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      const at::PoseLandmarks l = tracker.process(rgb, i / 30.0);
      if (!l.found) continue;
      const cv::Mat selfie = segmenter.segment(rgb, l.region);
      std::map<std::string, cv::Mat> m;
      m["blazepose"] = l.mask > 0.5;
      m["selfie"] = selfie > 0.5;
      m["mean"] = (l.mask + selfie) > 1.0;
      m["either"] = m["blazepose"] | m["selfie"];
      m["both"] = m["blazepose"] & m["selfie"];
      const cv::Mat alpha = matter.matte(rgb, l.region);
      m["rvm"] = alpha > 0.5;
      m["matte"] = at::personsPart(alpha, l.mask, at::PersonMatter::kReach * l.region.size) > 0.5;
      cv::Mat person = m["either"].clone();
      cv::dilate(person, person, grow);  // his edge and shadow are not the room
      const cv::Rect b = cv::boundingRect(person);
      boxes.push_back(b);
      frames.push_back(rgb);
      covered.push_back(person);
      masks.push_back(std::move(m));
    }
    if (frames.size() < 10) throw std::runtime_error(video + ": the person is found in fewer than 10 frames");
    const at::MedianBackground room = at::medianBackground(frames, covered, 5);
    std::map<std::string, Counts> here;
    for (size_t f = 0; f < frames.size(); ++f) {
      cv::Mat diff, blurred, roomBlurred;
      cv::GaussianBlur(frames[f], blurred, cv::Size(5, 5), 0);
      cv::GaussianBlur(room.plate, roomBlurred, cv::Size(5, 5), 0);
      cv::absdiff(blurred, roomBlurred, diff);
      std::vector<cv::Mat> channels;
      cv::split(diff, channels);
      cv::Mat truth = cv::max(cv::max(channels[0], channels[1]), channels[2]) > 30;
      cv::morphologyEx(truth, truth, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
      cv::Mat judged = cv::Mat::zeros(truth.size(), CV_8U);
      judged(boxes[f]).setTo(255);
      judged &= room.seen;
      truth &= judged;
      for (const char* name : kMasks) {
        const cv::Mat mask = masks[f][name] & judged;
        Counts& c = here[name];
        c.both += cv::countNonZero(mask & truth);
        c.mask += cv::countNonZero(mask);
        c.truth += cv::countNonZero(truth);
        c.either += cv::countNonZero(mask | truth);
      }
      if (!out.empty() && f == frames.size() / 2) {
        cv::imwrite(out + "/" + cam + "_truth.png", truth);
        cv::imwrite(out + "/" + cam + "_judged.png", judged);
        cv::Mat bgr;
        cv::cvtColor(frames[f], bgr, cv::COLOR_RGB2BGR);
        cv::imwrite(out + "/" + cam + "_frame.jpg", bgr);
        for (const char* name : kMasks) cv::imwrite(out + "/" + cam + "_" + name + ".png", masks[f][name]);
      }
    }
    std::printf("  %s: %zu frames\n", cam, frames.size());
    for (const char* name : kMasks) {
      const Counts& c = here.at(name);
      std::printf("    %-10s IoU %.3f  precision %.3f  recall %.3f\n", name, c.both / std::max(1.0, c.either),
                  c.both / std::max(1.0, c.mask), c.both / std::max(1.0, c.truth));
      Counts& a = all[name];
      a.both += c.both, a.mask += c.mask, a.truth += c.truth, a.either += c.either;
    }
  }
  std::string best;
  for (const char* name : kMasks)
    if (best.empty() || all[name].both / all[name].either > all[best].both / all[best].either) best = name;
  std::printf("all cameras:");
  for (const char* name : kMasks) std::printf(" %s %.3f", name, all[name].both / std::max(1.0, all[name].either));
  std::printf("\nbest IoU: %s\n", best.c_str());
  return 0;
}
