// Benchmark of pose estimation: milliseconds per call of the detector and of each landmark model
// (lite, full, heavy) through cv::dnn, the tracker per frame on the Sports2D video, and the
// whole video -> skeleton stream pipeline in frames/s.
// Usage: pose_bench   (models: $ACTIONTRANSFER_POSE_MODELS, data: $ACTIONTRANSFER_DATA)
#include "bench_main.h"
#include "../encoder.h"
#include <gst/gst.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "perception/blazepose.h"
#include "perception/depthwise_convolution.h"
#include "perception/monocular_trajectory.h"
#include "perception/people_tracker.h"
#include "plugin.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

template <typename F>
void time(const char* what, F&& f, int runs = 20) {
  f();  // warm-up
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const auto t = Clock::now();
    f();
    ms.push_back(1000 * since(t));
  }
  std::sort(ms.begin(), ms.end());
  double mean = 0;
  for (double m : ms) mean += m / ms.size();
  std::printf("  %-40s best %6.1f ms, median %6.1f ms, mean %6.1f ms\n", what, ms.front(), ms[ms.size() / 2], mean);
}

// The frames scaled to `width` pixels across.
std::vector<cv::Mat> narrowed(const std::vector<cv::Mat>& frames, int width) {
  std::vector<cv::Mat> out;
  for (const cv::Mat& f : frames) {
    cv::Mat r;
    cv::resize(f, r, cv::Size(width, f.rows * width / f.cols), 0, 0, cv::INTER_AREA);
    out.push_back(r);
  }
  return out;
}

// Everybody tracked against one person, and the trajectory's share, on `frames` (the Sports2D
// video: two people and a phantom). The tracker's own clock splits each frame: the detector, the
// chosen person's landmarks, everybody else's; an extra person's cost is the others' runs (and
// carrying) over the frames each of them is in, against all the rest of a frame (the chosen
// person's runs, detection, filters). Where the others are looked at less often, their landmarks
// are compared with those of the run that looks at everybody every frame.
void peopleRuns(const std::string& dir, const std::vector<cv::Mat>& frames) {
  std::printf("everybody tracked, one chosen, and the trajectory (%dx%d)\n", frames[0].cols, frames[0].rows);
  const char* names[] = {"one person (max-people 1)", "everybody, each every frame", "everybody (video out)",
                         "everybody, skeleton stream", "one, split detection"};
  // Each frame's others (not the chosen one) in the every-frame run: what the others' landmarks
  // are held against.
  std::vector<std::vector<at::PoseLandmarks>> everyFrame(frames.size());
  for (int run = 0; run < 5; ++run) {
    // 0: one person's cost (the tracker asked for nobody but the first: maxPeople 1);
    // 1: everybody, each looked at every frame;
    // 2: everybody, the others looked at 15 times a second and carried between (poseestimate's
    //    video output, skeletonoverlay's);
    // 3: the same, held between (poseestimate's skeleton stream: transfer);
    // 4: one person with split detection (live's: one model a frame).
    at::PeopleTrackerOptions o;
    if (run == 0 || run == 4) o.maxPeople = 1;
    o.splitDetection = run == 4;
    at::PeopleTracker people(at::BlazePoseFiles::in(dir, at::BlazePoseVariant::Full),
                             at::BlazePoseFiles::in(dir, at::BlazePoseVariant::Lite).landmarks, o);
    if (run == 2) people.followOthersAt(15, at::OthersBetweenRuns::Carried);
    if (run == 3) people.followOthersAt(15, at::OthersBetweenRuns::Held);
    at::Camera camera;
    camera.width = frames[0].cols, camera.height = frames[0].rows;
    camera.K = at::intrinsicsFromDiagonalFov(camera.width, camera.height, at::kDefaultDiagonalFovDegrees);
    at::MonocularTrajectory trajectory(camera, false);
    const auto t = Clock::now();
    double tracked = 0, placing = 0, othersSeen = 0;  // othersSeen: people other than the chosen one, over frames
    int chosen = 0;
    std::vector<double> apart;  // the others' landmarks from the every-frame run's, % of the person's size
    for (size_t i = 0; i < frames.size(); ++i) {
      const at::PeopleFrame f = people.process(frames[i], i / 30.0);
      tracked += f.people.size();
      othersSeen += f.people.size() - (f.chosen >= 0 ? 1 : 0);
      chosen += f.chosen >= 0;
      if (f.chosen >= 0) {
        const auto p = Clock::now();
        trajectory.process(f.people[f.chosen], i / 30.0);
        placing += since(p);
      }
      for (size_t k = 0; k < f.people.size(); ++k) {
        if (static_cast<int>(k) == f.chosen) continue;
        if (run == 1) everyFrame[i].push_back(f.people[k]);
        if (run != 2 && run != 3) continue;
        // The every-frame run's person on the same body: the one whose box overlaps most (the
        // intersection against the two boxes' bounding rectangle, above a half).
        const cv::Rect2d box = at::landmarkBox(f.people[k]);
        const at::PoseLandmarks* same = nullptr;
        double best = 0.5;
        for (const at::PoseLandmarks& e : everyFrame[i]) {
          const cv::Rect2d other = at::landmarkBox(e);
          const double overlap = (box & other).area() / (box | other).area();
          if (overlap > best) best = overlap, same = &e;
        }
        if (!same) continue;
        for (int j = 11; j < at::kBlazePoseLandmarks; ++j)  // the body's, not the face's
          if (same->visibility[j] > 0.5)
            apart.push_back(100 * (f.people[k].image[j] - same->image[j]).head<2>().norm() / same->region.size);
      }
    }
    const double n = frames.size(), ms = 1000 * since(t) / n;
    const at::PeopleTrackerCosts& c = people.costs();
    const double perPerson = tracked / n, others = 1000 * c.others / n;
    std::printf("  %-27s %6.1f ms per frame (%.1f frames/s), %.2f people per frame, chosen in %d frames, %d detections;\n"
                "    %-25s finding people %.1f ms per frame (%d detector, %d lite runs), chosen landmarks %.1f (%d runs), "
                "others' %.1f (%d runs, %d carried), trajectory %.2f",
                names[run], ms, 1000 / ms, perPerson, chosen, people.detections(), "", 1000 * c.detector / n,
                c.detectorRuns, c.candidateRuns, 1000 * c.chosen / n, c.chosenRuns, others, c.otherRuns, c.carried,
                1000 * placing / n);
    // An extra person's cost in a frame he is in (the others' runs over the frames they are in)
    // against the rest of a frame's cost.
    if (othersSeen > 0.05 * n) std::printf("; each extra person %.0f%% of one", 100 * (others * n / othersSeen) / (ms - others));
    if (!apart.empty()) {
      std::sort(apart.begin(), apart.end());
      std::printf("; the others' landmarks %.1f%% (median) / %.1f%% (p90) of their size from the every-frame run's",
                  apart[apart.size() / 2], apart[apart.size() * 9 / 10]);
    }
    std::printf("\n");
  }
}

}  // namespace

int benchMain(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  const char* m = std::getenv("ACTIONTRANSFER_POSE_MODELS");
  const std::string dir = m ? m : AT_DEFAULT_POSE_MODELS;
  const char* d = std::getenv("ACTIONTRANSFER_DATA");
  const std::string video = std::string(d ? d : AT_DEFAULT_DATA) + "/video/sports2d/demo.mp4";
  std::printf("cv::dnn, %d threads\n", cv::getNumThreads());
  const bool peopleOnly = argc > 1 && std::string(argv[1]) == "--people";  // only the people and trajectory runs

  std::vector<cv::Mat> frames;
  cv::VideoCapture capture(video);
  cv::Mat bgr;
  while (capture.read(bgr)) {
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    frames.push_back(rgb);
  }
  if (frames.empty()) {
    std::fprintf(stderr, "pose_bench: cannot read %s\n", video.c_str());
    return 1;
  }
  if (peopleOnly) {
    peopleRuns(dir, frames);
    peopleRuns(dir, narrowed(frames, 640));
    return 0;
  }
  std::printf("models (Sports2D frame, 1768x994)\n");
  {
    // OpenCV's own depthwise layers, before ours is installed (the first PoseDetector does it).
    cv::dnn::Net theirs = cv::dnn::readNetFromTensorflow(dir + "/blazepose-detector.pb");
    const cv::Mat blob = cv::dnn::blobFromImage(cv::Mat(224, 224, CV_8UC3, cv::Scalar(90, 120, 150)), 2.0 / 255);
    std::vector<cv::Mat> out;
    time("detector net, OpenCV's depthwise layers", [&] {
      theirs.setInput(blob);
      theirs.forward(out, theirs.getUnconnectedOutLayersNames());
    });
    at::useFastConvolutionLayers();
    cv::dnn::Net ours = cv::dnn::readNetFromTensorflow(dir + "/blazepose-detector.pb");
    time("detector net, ours (lib/perception)", [&] {
      ours.setInput(blob);
      ours.forward(out, ours.getUnconnectedOutLayersNames());
    });
  }
  at::PoseDetector detector(dir + "/blazepose-detector.pb");
  const cv::Mat& frame = frames[0];
  const cv::Mat square = frame(cv::Rect(0, 0, frame.rows, frame.rows)).clone();
  time("detector, one 224x224 view", [&] { detector.detect(square); });
  time("detector, wide frame (full + 3 tiles)", [&] { detector.detect(frame); });
  const auto found = detector.detect(frame);
  if (!found) return 1;
  for (auto v : {at::BlazePoseVariant::Lite, at::BlazePoseVariant::Full, at::BlazePoseVariant::Heavy}) {
    at::PoseLandmarker landmarker(at::BlazePoseFiles::in(dir, v).landmarks);
    time((std::string("landmarks ") + at::blazePoseVariantName(v)).c_str(), [&] { landmarker.run(frame, found->region()); });
    time((std::string("landmarks ") + at::blazePoseVariantName(v) + " + mask at frame size").c_str(),
         [&] { landmarker.run(frame, found->region(), true); });
  }

  std::printf("tracking the Sports2D video (%zu frames, decoded beforehand)\n", frames.size());
  for (auto v : {at::BlazePoseVariant::Lite, at::BlazePoseVariant::Full, at::BlazePoseVariant::Heavy}) {
    at::PoseTracker tracker(at::BlazePoseFiles::in(dir, v));
    const auto t = Clock::now();
    int withPerson = 0;
    for (size_t i = 0; i < frames.size(); ++i) withPerson += tracker.process(frames[i], i / 30.0).found;
    const double s = since(t);
    std::printf("  %-6s %6.1f ms per frame (%.1f frames/s), person in %d of %zu frames, %d detections\n",
                at::blazePoseVariantName(v), 1000 * s / frames.size(), frames.size() / s, withPerson, frames.size(),
                tracker.detections());
  }

  peopleRuns(dir, frames);
  peopleRuns(dir, narrowed(frames, 640));  // a laptop's case: 640 pixels wide

  std::printf("pipelines on the Sports2D video (decoding included)\n");
  const std::string source = "filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate model=";
  const std::pair<const char*, std::string> lines[] = {
      {"lite", " ! application/x-skeleton,space=image ! fakesink"},
      {"full", " ! application/x-skeleton,space=image ! fakesink"},
      {"full", " trajectory=false ! application/x-skeleton ! fakesink"},
      {"full", " ! application/x-skeleton ! fakesink"},
      {"full", " ! skelretarget target-model=default ! smplposegen ! smplrender ! video/x-raw,width=640,height=480 ! "
               "queue max-size-buffers=4 ! videoconvert ! video/x-raw,format=I420 ! " + x264Encoder() +
               " ! mp4mux ! filesink location=/dev/null"}};
  for (const auto& [variant, rest] : lines) {
    const std::string launch = source + variant + rest;
    GstElement* p = gst_parse_launch(launch.c_str(), nullptr);
    const auto t = Clock::now();
    gst_element_set_state(p, GST_STATE_PLAYING);
    GstBus* bus = gst_element_get_bus(p);
    GstMessage* msg = gst_bus_timed_pop_filtered(bus, GST_CLOCK_TIME_NONE,
                                                 static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
    const double s = since(t);
    std::printf("  poseestimate model=%s%s\n    %s: %.1f frames/s (%zu frames in %.1f s)\n", variant, rest.c_str(),
                GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS ? "ok" : "ERROR", frames.size() / s, frames.size(), s);
    gst_message_unref(msg);
    gst_object_unref(bus);
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  }
  return 0;
}
