// BlazePose through cv::dnn (lib/perception) on real pictures: the COCO skier against its
// annotation, reference landmarks recorded once from the converted models (and looked at), the
// person mask against the COCO outline, the Sports2D video tracked frame to frame, and bad files.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/error.h"
#include "perception/blazepose.h"
#include "perception/person_matter.h"
#include "perception/person_segmenter.h"
#include "perception/one_euro.h"
#include "perception/people_tracker.h"
#include "coco_pck.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {


// COCO-17 joints as BlazePose landmarks.
const int kCocoFromBlazePose[17] = {0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28};

struct Skier {
  cv::Mat rgb;
  nlohmann::json annotation;
};

Skier loadSkier(const std::string& dir) {
  Skier s;
  cv::cvtColor(cv::imread(dir + "/000000000785.jpg"), s.rgb, cv::COLOR_BGR2RGB);
  std::ifstream in(dir + "/000000000785_annotations.json");
  s.annotation = nlohmann::json::parse(in)["annotations"][0];
  return s;
}

double pck(const PoseLandmarks& l, const nlohmann::json& a, double fraction) {
  std::array<Eigen::Vector2d, 17> points;
  std::array<bool, 17> found;
  for (int j = 0; j < 17; ++j) points[j] = l.image[kCocoFromBlazePose[j]].head<2>(), found[j] = true;
  return cocoPck(a, points, found, fraction);
}

}  // namespace

TEST(BlazePose, SkierMatchesItsCocoAnnotation) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const Skier skier = loadSkier(dataDir() + "/images/coco_skier");
  for (BlazePoseVariant v : {BlazePoseVariant::Lite, BlazePoseVariant::Full, BlazePoseVariant::Heavy}) {
    const BlazePoseFiles files = BlazePoseFiles::in(testPoseModelDir(), v);
    if (!fileExists(files.landmarks)) continue;
    PoseTrackerOptions o;
    o.mask = true;
    PoseTracker tracker(files, o);
    const PoseLandmarks l = tracker.process(skier.rgb, 0.0);
    ASSERT_TRUE(l.found) << blazePoseVariantName(v);
    const double score = pck(l, skier.annotation, 0.1);
    std::printf("skier PCK@0.1 %s: %.3f\n", blazePoseVariantName(v), score);
    EXPECT_GE(score, 0.85) << blazePoseVariantName(v);
  }
}

TEST(BlazePose, ConvertedFullModelGivesTheRecordedLandmarks) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const Skier skier = loadSkier(dataDir() + "/images/coco_skier");
  const BlazePoseFiles files = BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Full);
  PoseDetector detector(files.detector);
  const auto d = detector.detect(skier.rgb);
  ASSERT_TRUE(d);
  // Recorded from this conversion (drawn and looked at: hips centre on the pelvis, the second
  // point above the hat).
  EXPECT_NEAR(d->score, 0.956, 0.01);
  EXPECT_NEAR(d->keypoints[0].x(), 423.3, 2.0);
  EXPECT_NEAR(d->keypoints[0].y(), 235.2, 2.0);
  EXPECT_NEAR(d->keypoints[1].x(), 364.0, 2.0);
  EXPECT_NEAR(d->keypoints[1].y(), 32.6, 2.0);
  PoseLandmarker landmarker(files.landmarks);
  const PoseLandmarks l = landmarker.run(skier.rgb, d->region(), true);
  EXPECT_GT(l.poseFlag, 0.99);
  struct Recorded {
    int landmark;
    double x, y;
  };
  for (const Recorded& r : {Recorded{0, 365.6, 84.4}, Recorded{23, 430.0, 210.4}, Recorded{24, 401.2, 218.4},
                            Recorded{27, 484.8, 365.6}, Recorded{28, 399.7, 344.4}}) {
    EXPECT_NEAR(l.image[r.landmark].x(), r.x, 2.5) << "landmark " << r.landmark;
    EXPECT_NEAR(l.image[r.landmark].y(), r.y, 2.5) << "landmark " << r.landmark;
  }
  // World landmarks: metres around the hips; the skier's legs are about 0.8 m long.
  const Eigen::Vector3d hips = 0.5 * (l.world[23] + l.world[24]);
  EXPECT_LT(hips.norm(), 0.05);
  const double leg = (l.world[23] - l.world[25]).norm() + (l.world[25] - l.world[27]).norm();
  EXPECT_GT(leg, 0.6);
  EXPECT_LT(leg, 1.1);
  // The person mask covers the COCO outline of the skier.
  cv::Mat truth(skier.rgb.size(), CV_8U, cv::Scalar(0));
  for (const auto& polygon : skier.annotation["segmentation"]) {
    std::vector<cv::Point> pts;
    for (size_t i = 0; i + 1 < polygon.size(); i += 2)
      pts.emplace_back(cvRound(polygon[i].get<double>()), cvRound(polygon[i + 1].get<double>()));
    cv::fillPoly(truth, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
  }
  const cv::Mat mask = l.mask > 0.5;
  const double iou = static_cast<double>(cv::countNonZero(mask & truth)) / cv::countNonZero(mask | truth);
  std::printf("skier mask IoU with the COCO outline: %.3f\n", iou);
  EXPECT_GT(iou, 0.7);
}

TEST(BlazePose, Sports2dVideoIsTrackedAndSmoothingLowersJitter) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  std::vector<cv::Mat> frames;
  cv::VideoCapture capture(video);
  cv::Mat bgr;
  while (frames.size() < 120 && capture.read(bgr)) {
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    frames.push_back(rgb);
  }
  ASSERT_EQ(frames.size(), 120u);
  double jitter[2] = {0, 0};
  for (int smooth = 0; smooth < 2; ++smooth) {
    PoseTrackerOptions o;
    o.smoothing = smooth == 1;
    PoseTracker tracker(BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Full), o);
    std::vector<PoseLandmarks> out;
    int found = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
      out.push_back(tracker.process(frames[i], i / 30.0));
      found += out.back().found;
    }
    EXPECT_GE(found, 0.95 * frames.size()) << (smooth ? "smoothed" : "raw");
    EXPECT_LT(tracker.detections(), 10) << "it tracks rather than detecting every frame";
    // Jitter: the mean size of the second difference of the torso landmarks, pixels.
    int n = 0;
    for (size_t i = 2; i < out.size(); ++i) {
      if (!out[i].found || !out[i - 1].found || !out[i - 2].found) continue;
      for (int k : {11, 12, 23, 24}) {
        jitter[smooth] += (out[i].image[k] - 2 * out[i - 1].image[k] + out[i - 2].image[k]).head<2>().norm();
        ++n;
      }
    }
    jitter[smooth] /= std::max(1, n);
  }
  std::printf("Sports2D torso jitter: %.2f px raw, %.2f px smoothed\n", jitter[0], jitter[1]);
  EXPECT_LT(jitter[1], 0.9 * jitter[0]);
}

// Live use: a frame runs one model. With split detection a frame in which the detector ran gives
// nobody (whom it found is looked at in the next frame), and the person is kept nearly as often.
TEST(People, SplitDetectionRunsOneModelAFrameAndKeepsThePerson) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  // Every third frame at 640 wide: a camera at 30/s processed at about 10/s, as live runs it.
  std::vector<cv::Mat> frames;
  cv::VideoCapture capture(video);
  cv::Mat bgr;
  for (int i = 0; capture.read(bgr); ++i) {
    if (i % 3) continue;
    cv::Mat rgb;
    cv::resize(bgr, rgb, cv::Size(640, bgr.rows * 640 / bgr.cols), 0, 0, cv::INTER_AREA);
    cv::cvtColor(rgb, rgb, cv::COLOR_BGR2RGB);
    frames.push_back(rgb);
  }
  ASSERT_GT(frames.size(), 70u);
  int posed[2] = {0, 0}, posedAtDetection[2] = {0, 0}, detections[2] = {0, 0};
  for (int split = 0; split < 2; ++split) {
    PeopleTrackerOptions o;
    o.maxPeople = 1;
    o.splitDetection = split == 1;
    const BlazePoseFiles files = BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Lite);
    PeopleTracker people(files, files.landmarks, o);
    for (size_t i = 0; i < frames.size(); ++i) {
      const int before = people.detections();
      const PeopleFrame f = people.process(frames[i], i / 10.0);
      posed[split] += f.chosen >= 0;
      if (people.detections() > before) posedAtDetection[split] += f.chosen >= 0;
    }
    detections[split] = people.detections();
  }
  std::printf("every third Sports2D frame at 640: posed in %d / %d frames (%d / %d detections), unsplit / split\n",
              posed[0], posed[1], detections[0], detections[1]);
  EXPECT_GT(posedAtDetection[0], 0) << "unsplit, a detection frame poses whom it found";
  EXPECT_EQ(posedAtDetection[1], 0) << "split, a detection frame runs no landmark model";
  EXPECT_GE(posed[1], 0.9 * posed[0]);
  EXPECT_GE(posed[1], 0.8 * frames.size());
}

TEST(BlazePose, Pose2SimCamerasFindTheMan) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(first, "multiview/pose2sim_single/videos/cam01.mp4");
  for (const char* cam : {"cam01", "cam02", "cam03"}) {
    cv::VideoCapture capture(dataDir() + "/multiview/pose2sim_single/videos/" + cam + ".mp4");
    PoseTracker tracker(BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Lite));
    cv::Mat bgr, rgb;
    int frames = 0, found = 0;
    while (frames < 40 && capture.read(bgr)) {
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      found += tracker.process(rgb, frames / 60.0).found;
      ++frames;
    }
    ASSERT_EQ(frames, 40) << cam;
    EXPECT_GE(found, 38) << cam;
  }
}

// BlazePose's landmarks and mask of a photo (the full model, the photo on its own).
static PoseLandmarks landmarksWithMask(const cv::Mat& rgb) {
  PoseTrackerOptions o;
  o.mask = true;
  PoseTracker tracker(BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Full), o);
  return tracker.process(rgb, 0.0);
}

// The selfie segmenter on BlazePose's region of the skier: a person mask over the skier, mostly
// inside BlazePose's own, and nothing far from him; a missing model names the file.
TEST(PersonSegmenter, FindsTheSkierWhereBlazePoseDoes) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const Skier skier = loadSkier(dataDir() + "/images/coco_skier");
  const PoseLandmarks l = landmarksWithMask(skier.rgb);
  ASSERT_TRUE(l.found);
  PersonSegmenter segmenter(PersonSegmenter::fileIn(testPoseModelDir()));
  const cv::Mat selfie = segmenter.segment(skier.rgb, l.region) > 0.5, blazepose = l.mask > 0.5;
  ASSERT_EQ(selfie.size(), skier.rgb.size());
  const double overlap = static_cast<double>(cv::countNonZero(selfie & blazepose)) / std::max(1, cv::countNonZero(selfie | blazepose));
  cv::Mat far;
  cv::dilate(blazepose, far, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(61, 61)));
  const double outside = static_cast<double>(cv::countNonZero(selfie & ~far)) / std::max(1, cv::countNonZero(selfie));
  std::printf("skier: selfie mask %d px, IoU with BlazePose's %.3f, %.3f of it far from him\n", cv::countNonZero(selfie), overlap, outside);
  EXPECT_GT(overlap, 0.8);
  EXPECT_LT(outside, 0.1);
  EXPECT_THROW(PersonSegmenter("/no/such/selfie.pb"), InputError);
}

// The skier's outline as COCO's annotators drew it (polygons, frame pixels).
static cv::Mat cocoOutline(const nlohmann::json& annotation, cv::Size size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  std::vector<std::vector<cv::Point>> polygons;
  for (const auto& polygon : annotation.at("segmentation")) {
    polygons.emplace_back();
    for (size_t i = 0; i + 1 < polygon.size(); i += 2)
      polygons.back().emplace_back(cvRound(polygon[i].get<double>()), cvRound(polygon[i + 1].get<double>()));
  }
  cv::fillPoly(mask, polygons, cv::Scalar(255));
  return mask;
}

static double iou(const cv::Mat& a, const cv::Mat& b) {
  return static_cast<double>(cv::countNonZero(a & b)) / std::max(1, cv::countNonZero(a | b));
}

// Robust Video Matting on the skier, against the outline COCO's annotators drew: as close to it as
// BlazePose's smooth mask, with a sharper edge (fewer pixels half person, half snow); a missing
// model names the file.
TEST(PersonMatter, MattesTheSkierAsCloseToHisOutlineAsBlazePoseWithASharperEdge) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  if (!fileExists(PersonMatter::fileIn(testPoseModelDir()))) GTEST_SKIP() << "no rvm.pb (scripts/setup converts it)";
  const Skier skier = loadSkier(dataDir() + "/images/coco_skier");
  const PoseLandmarks l = landmarksWithMask(skier.rgb);
  ASSERT_TRUE(l.found);
  const cv::Mat outline = cocoOutline(skier.annotation, skier.rgb.size());
  PersonMatter matter(PersonMatter::fileIn(testPoseModelDir()));
  const cv::Mat once = matter.matteStill(skier.rgb, l.region, l.mask, 1);
  const cv::Mat alpha = matter.matteStill(skier.rgb, l.region, l.mask);
  ASSERT_EQ(alpha.size(), skier.rgb.size());
  ASSERT_EQ(alpha.type(), CV_32F);
  const double matteIou = iou(alpha > 0.5, outline), blazeposeIou = iou(l.mask > 0.5, outline);
  const double soft = static_cast<double>(cv::countNonZero((alpha > 0.1) & (alpha < 0.9))) / std::max(1, cv::countNonZero(alpha > 0.5));
  const double blazeposeSoft =
      static_cast<double>(cv::countNonZero((l.mask > 0.1) & (l.mask < 0.9))) / std::max(1, cv::countNonZero(l.mask > 0.5));
  std::printf("skier against COCO's outline: matte IoU %.3f (one pass %.3f), BlazePose's mask %.3f; soft edge %.3f vs %.3f of the area\n",
              matteIou, iou(once > 0.5, outline), blazeposeIou, soft, blazeposeSoft);
  EXPECT_GT(matteIou, blazeposeIou - 0.01);
  EXPECT_GT(matteIou, 0.85);
  EXPECT_LT(soft, 0.8 * blazeposeSoft);
  cv::Mat look;
  alpha.convertTo(look, CV_8U, 255);
  cv::imwrite("skier_matte.png", look);
  l.mask.convertTo(look, CV_8U, 255);
  cv::imwrite("skier_blazepose.png", look);
  cv::imwrite("skier_outline.png", outline);
  // Her face pixelated, as data sets blur faces for privacy: the matte misses it, BlazePose's mask
  // does not, and the head stays hers.
  cv::Mat blurred = skier.rgb.clone();
  const Eigen::Vector3d nose = l.image[0];
  const int side = static_cast<int>(0.12 * l.region.size);
  const cv::Rect face = cv::Rect(cvRound(nose.x()) - side / 2, cvRound(nose.y()) - side / 2, side, side) & cv::Rect(0, 0, blurred.cols, blurred.rows);
  cv::Mat cells;
  cv::resize(blurred(face), cells, cv::Size(4, 4), 0, 0, cv::INTER_AREA);
  cv::resize(cells, blurred(face), face.size(), 0, 0, cv::INTER_NEAREST);
  const cv::Mat veiled = matter.matteStill(blurred, l.region, l.mask);
  EXPECT_GT(veiled.at<float>(cvRound(nose.y()), cvRound(nose.x())), 0.5);
  EXPECT_GT(iou(veiled > 0.5, outline), 0.85);
  EXPECT_THROW(PersonMatter("/no/such/rvm.pb"), InputError);
}

// What the matte keeps: the pieces the person's mask covers, not a neighbour beside him, nor a
// piece of something that touches him beyond the mask's reach.
TEST(PersonMatter, KeepsOnlyThePersonsPieces) {
  cv::Mat alpha = cv::Mat::zeros(200, 300, CV_32F), person = cv::Mat::zeros(200, 300, CV_32F);
  cv::rectangle(alpha, cv::Rect(40, 40, 50, 120), cv::Scalar(1), cv::FILLED);    // him
  cv::rectangle(alpha, cv::Rect(200, 40, 50, 120), cv::Scalar(1), cv::FILLED);   // somebody else
  cv::rectangle(alpha, cv::Rect(90, 90, 80, 10), cv::Scalar(1), cv::FILLED);     // a pole touching him
  cv::rectangle(person, cv::Rect(44, 44, 44, 112), cv::Scalar(1), cv::FILLED);  // BlazePose's, a little inside
  const cv::Mat kept = keepThePerson(alpha, person, 10);
  EXPECT_FLOAT_EQ(kept.at<float>(100, 60), 1.f);   // him
  EXPECT_FLOAT_EQ(kept.at<float>(40, 40), 1.f);    // his edge, outside BlazePose's mask
  EXPECT_FLOAT_EQ(kept.at<float>(100, 220), 0.f);  // the other person
  EXPECT_FLOAT_EQ(kept.at<float>(95, 95), 1.f);    // the pole near him
  EXPECT_FLOAT_EQ(kept.at<float>(95, 160), 0.f);   // ... and far from him
  EXPECT_EQ(cv::countNonZero(keepThePerson(alpha, cv::Mat::zeros(200, 300, CV_32F), 10)), 0);
  // His head, which the matte missed whole (a pixelated face): the mask's; a thin band of the
  // mask past the matte's edge stays the matte's.
  cv::Mat withHead = person.clone();
  cv::rectangle(withHead, cv::Rect(50, 5, 30, 35), cv::Scalar(1), cv::FILLED);  // the head, above his matte
  cv::rectangle(withHead, cv::Rect(44, 40, 50, 6), cv::Scalar(1), cv::FILLED);  // a band beside his shoulder
  const cv::Mat his = personsPart(alpha, withHead, 10);
  EXPECT_FLOAT_EQ(his.at<float>(20, 65), 1.f);
  EXPECT_FLOAT_EQ(his.at<float>(42, 92), 0.f);
  EXPECT_FLOAT_EQ(his.at<float>(100, 220), 0.f);
}

TEST(BlazePose, MissingAndCorruptModelsNameTheFile) {
  try {
    PoseDetector d("/no/such/blazepose-detector.pb");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/blazepose-detector.pb"), std::string::npos);
  }
  const std::string junk = writeTemp("junk.pb", "this is not a graph");
  try {
    PoseLandmarker l(junk);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(junk), std::string::npos) << e.what();
  }
}

TEST(OneEuro, SmoothsNoiseAndFollowsMoves) {
  OneEuroFilter still({1.0, 0.0, 1.0});
  double raw = 0, smoothed = 0, last = 0;
  for (int i = 0; i < 300; ++i) {
    const double noise = (i % 2 ? 1.0 : -1.0);
    const double y = still.filter(10 + noise, i / 30.0);
    if (i > 30) {
      raw += 1.0;
      smoothed += (y - 10) * (y - 10);
    }
    last = y;
  }
  EXPECT_LT(smoothed, 0.2 * raw);
  EXPECT_NEAR(last, 10, 0.5);
  // A fast move with a high beta is followed closely.
  OneEuroFilter fast({1.0, 5.0, 1.0});
  double y = 0;
  for (int i = 0; i < 30; ++i) y = fast.filter(i * 10.0, i / 30.0);
  EXPECT_GT(y, 290 - 30);
}

TEST(BlazePose, DetectorCountsThePeople) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  PoseDetector detector(BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Full).detector);
  // The skier is alone.
  const Skier skier = loadSkier(dataDir() + "/images/coco_skier");
  const auto alone = detector.detectAll(skier.rgb);
  ASSERT_EQ(alone.size(), 1u);
  EXPECT_EQ(alone[0].score, detector.detect(skier.rgb)->score);  // detect() is the best of them
  // Two skiers side by side are two people, left and right.
  cv::Mat two;
  cv::hconcat(skier.rgb, skier.rgb, two);
  const auto both = detector.detectAll(two);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_NEAR(std::abs(both[0].box.x - both[1].box.x), skier.rgb.cols, 0.1 * skier.rgb.cols);
  EXPECT_LE(both[1].score, both[0].score);
  EXPECT_TRUE(detector.detectAll(cv::Mat(480, 640, CV_8UC3, cv::Scalar(40, 40, 40))).empty());
}
