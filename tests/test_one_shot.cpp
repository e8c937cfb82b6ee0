// The one-shot job from ordinary photos, as a user sees it: the performer stands on the photo's
// floor where the target stood, faces as the target did, stays in the picture, and any photo size
// encodes. Frame 0 of a Pose2Sim video serves as an uncalibrated phone photo.
#include <gtest/gtest.h>
#include <gst/gst.h>


#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "motion/motion_stream.h"
#include "perception/blazepose.h"
#include "plugin.h"
#include "common/camera.h"
#include "render/body_framing.h"
#include "skeleton/layout.h"
#include "target/target_profile.h"
#include "cli_run.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace {

using Result = CliResult;
Result run(const std::string& args) { return runCli(args); }

std::string poseModels() {
  const char* m = std::getenv("ACTIONTRANSFER_POSE_MODELS");
  return m ? m : "";
}

// Runs a launch line in-process to EOS; false (with the message) on an error.
bool play(const std::string& line, std::string& error) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(line.c_str(), &err);
  if (!p) {
    error = err ? err->message : "bad line";
    g_clear_error(&err);
    return false;
  }
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 120 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  bool ok = m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS;
  if (m && !ok) {
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    error = e->message;
    g_error_free(e);
  } else if (!m) {
    error = "no end within 120 s";
  }
  if (m) gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return ok;
}

// The retargeted skeletons of a motion on a target, in smpl-24.
at::SkeletonSequence retargeted(const std::string& motion, const std::string& target, const std::string& extra, const std::string& out) {
  std::string error;
  EXPECT_TRUE(play("filesrc location=" + motion + " ! motionparse layout=smpl-24 ! skelretarget target=" + target + " " + extra +
                       " ! motionenc format=json ! filesink location=" + out,
                   error))
      << error;
  return at::readMotionFile(out);
}

double facingYaw(const at::Skeleton& s) {  // across the hips, left minus right, turned to the front
  const Eigen::Vector3d across = s.position[1] - s.position[2];
  const Eigen::Vector3d front = across.cross(Eigen::Vector3d::UnitY());
  return std::atan2(front.x(), front.z());
}

class OneShot : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    gst_init(nullptr, nullptr);
    actiontransfer_register_static();
    dir_ = writeTemp("oneshot", "") + ".d";
    fs::create_directories(dir_);
    cv::VideoCapture video(dataDir() + "/multiview/pose2sim_single/videos/cam02.mp4");
    cv::Mat frame;
    if (video.read(frame)) cv::imwrite(dir_ + "/cam02.png", frame);
    if (fileExists(poseModels() + "/blazepose-full.pb") && fileExists(dir_ + "/cam02.png"))
      run("target " + dir_ + "/cam02.png --atlas 128 -o " + dir_ + "/cam02.target");
  }
  void SetUp() override {
    if (!fileExists(poseModels() + "/blazepose-full.pb")) GTEST_SKIP() << "no pose models";
    if (!fileExists(dir_ + "/cam02.target/profile.json")) GTEST_SKIP() << "no Pose2Sim frame or no profile";
  }
  static std::string dir_;
};
std::string OneShot::dir_;

}  // namespace

// The man on the platform in cam02's frame 0, photographed by an unknown camera, walks CMU 02_01.
TEST_F(OneShot, ThePerformerStandsOnThePhotosFloorAndStaysInView) {
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh", target = dir_ + "/cam02.target";
  // Over the plate (to find his ankles as in the photo) and over nothing (his mask).
  Result r = run("transfer --target " + target + " --motion " + walk + " --size 270x480 -o " + dir_ + "/plate_%03d.png");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run("transfer --target " + target + " --motion " + walk + " --size 270x480 --background transparent -o " + dir_ +
          "/mask_%03d.png");
  ASSERT_EQ(r.code, 0) << r.output;

  // Frame 0: his ankles where the man's were in the photo (both found by BlazePose).
  at::PoseTrackerOptions to;
  to.mask = true;
  to.smoothing = false;
  at::PoseTracker tracker(at::BlazePoseFiles::in(poseModels(), at::BlazePoseVariant::Full), to);
  cv::Mat photo = cv::imread(dir_ + "/cam02.png"), small, rgb;
  cv::resize(photo, small, cv::Size(270, 480), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
  const at::PoseLandmarks inPhoto = tracker.process(rgb, 0);
  ASSERT_TRUE(inPhoto.found);
  const double height = cv::boundingRect(inPhoto.mask > 0.5).height;
  cv::Mat first = cv::imread(dir_ + "/plate_000.png");
  ASSERT_FALSE(first.empty());
  cv::cvtColor(first, rgb, cv::COLOR_BGR2RGB);
  tracker.reset();
  const at::PoseLandmarks inRender = tracker.process(rgb, 0);
  ASSERT_TRUE(inRender.found);
  const Eigen::Vector2d photoAnkles = 0.5 * (inPhoto.image[27] + inPhoto.image[28]).head<2>();
  const Eigen::Vector2d renderAnkles = 0.5 * (inRender.image[27] + inRender.image[28]).head<2>();
  EXPECT_LT((renderAnkles - photoAnkles).norm() / height, 0.06)
      << "photo ankles " << photoAnkles.transpose() << ", rendered " << renderAnkles.transpose() << ", person " << height << " px";
  // His first frame's mask overlaps the man's in the photo (the same place, the same size).
  const cv::Mat mask0 = cv::imread(dir_ + "/mask_000.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mask0.type(), CV_8UC4);
  cv::Mat alpha;
  cv::extractChannel(mask0, alpha, 3);
  const cv::Rect rendered = cv::boundingRect(alpha > 127), real = cv::boundingRect(inPhoto.mask > 0.5);
  EXPECT_GT(static_cast<double>((rendered & real).area()) / (rendered | real).area(), 0.5) << rendered << " vs " << real;
  EXPECT_NEAR(rendered.br().y, real.br().y, 0.05 * height) << "the soles";

  // Every frame: the whole body inside the picture, never much larger than at the start.
  int frames = 0, inView = 0;
  double largest = 0;
  for (;; ++frames) {
    char name[64];
    std::snprintf(name, sizeof name, "/mask_%03d.png", frames);
    const cv::Mat f = cv::imread(dir_ + name, cv::IMREAD_UNCHANGED);
    if (f.empty()) break;
    cv::extractChannel(f, alpha, 3);
    const cv::Rect box = cv::boundingRect(alpha > 127);
    inView += !box.empty() && box.x > 0 && box.y > 0 && box.br().x < f.cols && box.br().y < f.rows;
    largest = std::max(largest, static_cast<double>(box.height));
  }
  EXPECT_EQ(frames, 86);
  EXPECT_GE(inView, frames * 98 / 100) << inView << " of " << frames << " frames wholly in view";
  EXPECT_LE(largest / rendered.height, 1.5);

  // On the floor: the lower ankle at the profile's ankle height above y = 0, frame after frame
  // (a walk keeps one foot down), and facing at the start as the man did in the photo.
  const at::TargetProfile p = at::loadTargetProfile(target);
  EXPECT_NEAR(p.floorAnchor.y(), 0.0, 1e-6);  // the levelled world: the floor is y = 0
  const at::SkeletonSequence s = retargeted(walk, target, "", dir_ + "/walk.json");
  ASSERT_GT(s.frames.size(), 300u);
  std::vector<double> lower;
  for (const at::Skeleton& f : s.frames) lower.push_back(std::min(f.position[7].y(), f.position[8].y()) - p.ankleHeight);
  std::sort(lower.begin(), lower.end());
  EXPECT_LT(std::abs(lower[lower.size() / 2]), 0.03) << "median lower ankle above its standing height";
  EXPECT_GT(lower.front(), -0.05) << "into the floor";
  EXPECT_LT(lower.back(), 0.15) << "floating";
  const Eigen::Vector3d facing = at::bodyFacing(p.views[p.mainView].pose);
  const double want = std::atan2(facing.x(), facing.z());
  EXPECT_LT(std::abs(std::remainder(facingYaw(s.frames[0]) - want, 2 * M_PI)), 20 * M_PI / 180);
}

TEST_F(OneShot, InPlaceKeepsThePelvisOverItsStart) {
  const at::SkeletonSequence s =
      retargeted(dataDir() + "/mocap/cmu/02_01.bvh", dir_ + "/cam02.target", "trajectory=in-place", dir_ + "/inplace.json");
  ASSERT_GT(s.frames.size(), 300u);
  double far = 0;
  for (const at::Skeleton& f : s.frames)
    far = std::max(far, std::hypot(f.position[0].x() - s.frames[0].position[0].x(), f.position[0].z() - s.frames[0].position[0].z()));
  EXPECT_LT(far, 0.01) << "the pelvis moved over the floor";
  // The default, for comparison, travels: the walk goes somewhere.
  const at::SkeletonSequence fit = retargeted(dataDir() + "/mocap/cmu/02_01.bvh", dir_ + "/cam02.target", "", dir_ + "/fit.json");
  const Eigen::Vector3d travel = fit.frames.back().position[0] - fit.frames.front().position[0];
  EXPECT_GT(std::hypot(travel.x(), travel.z()), 0.5);
  const Result bad = run("transfer --target " + dir_ + "/cam02.target --motion " + dataDir() +
                         "/mocap/cmu/02_01.bvh --trajectory sideways -o " + dir_ + "/x.mp4");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--trajectory: fit, keep or in-place"), std::string::npos) << bad.output;
}

TEST_F(OneShot, AnOddPhotoSizeEncodesToMp4) {
  // The COCO skier is 640x425: H.264 wants even sizes; the tool renders 640x426 and says so.
  const std::string out = dir_ + "/skier.mp4";
  const Result r = run("transfer " + dataDir() + "/images/coco_skier/000000000785.jpg --atlas 64 --no-shape --motion " + dataDir() +
                       "/mocap/cmu/02_01.bvh -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("640x425 is odd"), std::string::npos) << r.output;
  cv::VideoCapture played(out);
  cv::Mat f;
  int frames = 0;
  while (played.read(f)) {
    EXPECT_EQ(f.size(), cv::Size(640, 426));
    ++frames;
  }
  EXPECT_EQ(frames, 86);
  const Result odd = run("transfer --target " + dir_ + "/cam02.target --motion " + dataDir() + "/mocap/cmu/02_01.bvh --size 135x241 -o " +
                         dir_ + "/odd.mkv");
  ASSERT_EQ(odd.code, 0) << odd.output;
  EXPECT_NE(odd.output.find("rendering 136x242"), std::string::npos) << odd.output;
}
