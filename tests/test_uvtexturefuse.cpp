// uvtexturefuse: photos with poseestimate's meta in, one atlas frame and a target profile out at
// EOS; the same result as the library's target step on the same frames; frames without a
// person are skipped with a warning; nothing usable is an error; properties are checked.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "body/model_file.h"
#include "fit/pose_prior.h"
#include "motion/motion_stream.h"
#include "skeleton/layout.h"
#include "gst_helpers.h"
#include "plugin.h"
#include "target/calibration.h"
#include "target/target_builder.h"
#include "target/target_profile.h"
#include "test_data.h"
#include "test_model.h"

namespace {

const char* kCalibration = "multiview/pose2sim_single/calibration/Calib_cams01-03.toml";

cv::Mat firstFrame(const std::string& cam) {
  cv::VideoCapture video(dataDir() + "/multiview/pose2sim_single/videos/" + cam + ".mp4");
  cv::Mat bgr, rgb;
  if (!video.read(bgr)) return {};
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// Messages of one type the harness's element posted, as text.
std::vector<std::string> busMessages(GstHarness* h, GstMessageType type) {
  std::vector<std::string> out;
  GstBus* bus = gst_element_get_bus(h->element);
  if (!bus) return out;
  while (GstMessage* m = gst_bus_pop_filtered(bus, type)) {
    GError* e = nullptr;
    if (type == GST_MESSAGE_WARNING) gst_message_parse_warning(m, &e, nullptr);
    else gst_message_parse_error(m, &e, nullptr);
    out.push_back(e->message);
    g_error_free(e);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  return out;
}

// The library's target step on frame 0 of some Pose2Sim cameras, calibrated, as photos.
at::TargetBuild buildFromFirstFrames(const std::vector<std::string>& cameras, at::TargetBuildOptions o) {
  static const at::PosePrior prior = at::loadPosePrior(std::getenv("ACTIONTRANSFER_PRIOR"));
  o.prior = &prior;
  at::TargetBuilder builder(testModel(), o);
  at::PoseTrackerOptions to;
  to.mask = true;
  at::PoseTracker tracker(at::BlazePoseFiles::in(testPoseModelDir(), at::BlazePoseVariant::Full), to);
  const std::string calibration = dataDir() + "/" + kCalibration;
  auto cams = at::readCalibration(calibration);
  at::calibrationToYUp(cams);
  for (const std::string& name : cameras) {
    at::TargetViewInput in;
    in.name = in.photo = name;
    in.rgb = firstFrame(name);
    tracker.reset();
    in.landmarks = tracker.process(in.rgb, 0.0);
    in.camera = at::calibratedCamera(cams, name, calibration).camera;
    builder.addView(in);
  }
  return builder.finish();
}

GstHarness* fuseHarness(const std::string& properties) {
  GstHarness* h = gst_harness_new_parse(("poseestimate tracking=false mask=blazepose ! uvtexturefuse " + properties).c_str());
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_object_unref(bus);
  return h;
}

TEST(UvTextureFuse, TwoCalibratedPhotosGiveTheAtlasAndAProfile) {
  NEED_MODEL();
  NEED_POSE_MODELS();
  AT_DATA_FILE(calibration, kCalibration);
  const cv::Mat cam01 = firstFrame("cam01"), cam02 = firstFrame("cam02");
  ASSERT_FALSE(cam01.empty());
  ASSERT_FALSE(cam02.empty());
  const std::string dir = "test-output/uvtexturefuse.target";
  std::system(("rm -rf " + dir).c_str());
  GstHarness* h = fuseHarness("atlas-size=256 calibration=" + calibration + " cameras=cam01,cam02 location=" + dir);
  gst_harness_set_src_caps_str(h, videoCaps(cam01, 1).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(cam01, 0, 1)), GST_FLOW_OK);
  // A frame without a person in between: skipped, with a warning naming it.
  const cv::Mat empty(cam01.rows, cam01.cols, CV_8UC3, cv::Scalar(40, 40, 40));
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(empty, 1, 1)), GST_FLOW_OK);
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(cam02, 2, 1)), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_try_pull(h), nullptr);  // nothing before EOS
  ASSERT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));
  std::vector<GstBuffer*> out = pullAll(h);
  ASSERT_EQ(out.size(), 1u);
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  GstVideoInfo info;
  ASSERT_TRUE(gst_video_info_from_caps(&info, caps));
  gst_caps_unref(caps);
  EXPECT_EQ(GST_VIDEO_INFO_FORMAT(&info), GST_VIDEO_FORMAT_RGB);
  EXPECT_EQ(GST_VIDEO_INFO_WIDTH(&info), 256);
  EXPECT_EQ(GST_VIDEO_INFO_HEIGHT(&info), 256);
  GstVideoFrame frame;
  ASSERT_TRUE(gst_video_frame_map(&frame, &info, out[0], GST_MAP_READ));
  const cv::Mat atlas = cv::Mat(256, 256, CV_8UC3, GST_VIDEO_FRAME_PLANE_DATA(&frame, 0), GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0)).clone();
  gst_video_frame_unmap(&frame);
  unrefAll(out);
  const std::vector<std::string> warnings = busMessages(h, GST_MESSAGE_WARNING);
  bool skipped = false;
  for (const auto& w : warnings) skipped = skipped || w.find("frame 1: no person") != std::string::npos;
  EXPECT_TRUE(skipped);
  gst_harness_teardown(h);

  // The profile: two views named after their cameras, one man in one place, the atlas written.
  const at::TargetProfile p = at::loadTargetProfile(dir);
  ASSERT_EQ(p.views.size(), 2u);
  EXPECT_EQ(p.views[0].name, "cam01");
  EXPECT_EQ(p.views[1].name, "cam02");
  EXPECT_LT((p.views[0].translation - p.views[1].translation).norm(), 0.3);
  // His cap and shorts: clothing offsets over the fitted body, one per skin vertex, some of them
  // outwards by more than a centimetre.
  ASSERT_EQ(static_cast<int>(p.surfaceOffsets.size()), testModel().skinVertices);
  EXPECT_GT(*std::max_element(p.surfaceOffsets.begin(), p.surfaceOffsets.end()), 0.01f);
  cv::Mat written = cv::imread(dir + "/texture.png");
  cv::cvtColor(written, written, cv::COLOR_BGR2RGB);
  EXPECT_EQ(cv::norm(written, atlas, cv::NORM_INF), 0.0);
  EXPECT_FALSE(cv::imread(dir + "/background.png").empty());
  EXPECT_FALSE(cv::imread(dir + "/fit_cam02.jpg").empty());
  // And each view's own colours, for the renderer's view-dependent appearance.
  for (const at::TargetView& v : p.views) {
    const cv::Mat own = cv::imread(dir + "/" + v.appearance, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(own.type(), CV_8UC4) << v.appearance;
    EXPECT_EQ(own.size(), written.size()) << v.appearance;
  }

  // The library's target step on the same frames gives the same texture.
  at::TargetBuildOptions o;
  o.atlasSize = 256;
  const at::TargetBuild b = buildFromFirstFrames({"cam01", "cam02"}, o);
  cv::Mat d;
  cv::absdiff(b.texture, atlas, d);
  EXPECT_LT(cv::mean(d)[0], 0.5);
}

// Calibrated photos taken at one moment show one body in one pose: it is fitted to all of them
// at once (triangulated), so its size is the images' own. Fitted one photo at a time, each body's
// distance, and so its size, is a guess: 1.72 m from cam01+cam02 and 1.86 m from cam02+cam03.
TEST(UvTextureFuse, CalibratedPhotosOfOneMomentGiveOneBodyOfTheMansOwnSize) {
  NEED_MODEL();
  NEED_POSE_MODELS();
  AT_DATA_FILE(trc, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc");
  const at::BodyModel& m = testModel();
  // His own keypoints at frame 0, triangulated by Pose2Sim from all three cameras: the truth here.
  const at::Skeleton truth = at::convertLayout(at::readMotionFile(trc).frames.at(0), at::jointLayout("smpl-24"));
  const int limbs[] = {1, 2, 4, 5, 7, 8, 16, 17, 18, 19, 20, 21};  // hips, knees, ankles, shoulders, elbows, wrists
  at::TargetBuildOptions o;
  o.atlasSize = 128;
  o.fitClothing = false;
  std::vector<double> statures;
  for (const std::vector<std::string>& pair : {std::vector<std::string>{"cam01", "cam02"}, std::vector<std::string>{"cam02", "cam03"}}) {
    const at::TargetBuild b = buildFromFirstFrames(pair, o);
    const at::TargetProfile& p = b.profile;
    ASSERT_EQ(p.views.size(), 2u);
    EXPECT_LT((p.views[0].translation - p.views[1].translation).norm(), 1e-9) << "one place";
    for (int j = 0; j < at::kBodyJoints; ++j) EXPECT_LT((p.views[0].pose[j] - p.views[1].pose[j]).norm(), 1e-9) << "one pose";
    const at::PosedSkeleton posed = at::forwardKinematics(m, at::regressJoints(m, at::shapedVertices(m, p.shape)),
                                                          p.views[0].pose, p.views[0].translation);
    double sum = 0;
    int n = 0;
    for (int j : limbs) {
      if (!truth.valid(j)) continue;
      sum += (posed.joints[j] - truth.position[j]).norm();
      ++n;
    }
    ASSERT_GE(n, 10);
    std::printf("%s+%s: stature %.3f m, limb joints %.1f cm from Pose2Sim's on average\n", pair[0].c_str(), pair[1].c_str(),
                p.stature, 100 * sum / n);
    // 7.0 and 7.4 cm here, mostly in depth along one camera pair's baseline, and partly how
    // BlazePose and Pose2Sim's detector place a hip or a shoulder.
    EXPECT_LT(sum / n, 0.09) << pair[0] << "+" << pair[1];
    statures.push_back(p.stature);
  }
  EXPECT_NEAR(statures[0], statures[1], 0.03) << "his size does not depend on which two cameras saw him";
}

// The colour balance does not depend on the atlas's size: a larger atlas has more texels on the
// sliver of skin at the edge of two views (cam02 and cam03 share 125 of 1024^2, 501 of 2048^2),
// where a few pixels of misfit give any ratio; it was once taken for an overlap, and the man came
// out half as blue from cam03.
TEST(UvTextureFuse, TheColourBalanceIsTheSameForEveryAtlasSize) {
  NEED_MODEL();
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam03.mp4");
  std::vector<std::vector<cv::Vec3f>> gains;
  for (int size : {1024, 2048}) {
    at::TargetBuildOptions o;
    o.atlasSize = size;
    o.fitClothing = false;
    o.refinePoses = false;
    gains.push_back(buildFromFirstFrames({"cam01", "cam02", "cam03"}, o).viewColourGains);
  }
  ASSERT_EQ(gains[0].size(), 3u);
  ASSERT_EQ(gains[1].size(), 3u);
  for (int v = 0; v < 3; ++v)
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(gains[1][v][c], gains[0][v][c], 0.02) << "view " << v << " channel " << c;
      EXPECT_LT(std::abs(std::log(gains[1][v][c])), std::log(1.3)) << "view " << v << " channel " << c;
    }
}

TEST(UvTextureFuse, AVideoGivesItsKeyframesAndTheMedianBackground) {
  NEED_MODEL();
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam02.mp4");
  cv::VideoCapture capture(video);
  std::vector<cv::Mat> frames;
  cv::Mat bgr;
  while (frames.size() < 24 && capture.read(bgr)) {
    cv::Mat rgb;
    cv::resize(bgr, bgr, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    frames.push_back(rgb);
  }
  ASSERT_EQ(frames.size(), 24u);
  const std::string dir = "test-output/uvtexturefuse_video.target";
  std::system(("rm -rf " + dir).c_str());
  GstHarness* h = gst_harness_new_parse(("poseestimate mask=blazepose ! uvtexturefuse atlas-size=128 keyframes=4 location=" + dir).c_str());
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_object_unref(bus);
  gst_harness_set_src_caps_str(h, videoCaps(frames[0], 60).c_str());
  const cv::Mat empty(frames[0].rows, frames[0].cols, CV_8UC3, cv::Scalar(40, 40, 40));
  for (int i = 0; i < 26; ++i)  // two frames without him at the end
    ASSERT_EQ(gst_harness_push(h, rgbBuffer(i < 24 ? frames[i] : empty, i, 60)), GST_FLOW_OK);
  ASSERT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));
  std::vector<GstBuffer*> out = pullAll(h);
  EXPECT_EQ(out.size(), 1u);
  unrefAll(out);
  for (const auto& w : busMessages(h, GST_MESSAGE_WARNING))
    EXPECT_EQ(w.find(": no person"), std::string::npos) << "a video's frames are not warned of one by one: " << w;
  gst_harness_teardown(h);
  const at::TargetProfile p = at::loadTargetProfile(dir);
  ASSERT_EQ(p.views.size(), 4u);
  EXPECT_EQ(p.views[0].name.rfind("video_f", 0), 0u) << p.views[0].name;
  // The plate is the room: where he stands in frame 0 it is not frame 0.
  cv::Mat plate = cv::imread(dir + "/background.png");
  ASSERT_EQ(plate.size(), frames[0].size());
  cv::cvtColor(plate, plate, cv::COLOR_BGR2RGB);
  cv::Mat diff;
  cv::absdiff(plate, frames[0], diff);
  cv::cvtColor(diff, diff, cv::COLOR_RGB2GRAY);
  EXPECT_LT(cv::mean(diff(cv::Rect(0, 0, 100, 300)))[0], 6.0) << "the wall left of him";
}

TEST(UvTextureFuse, NoUsablePhotoIsAnError) {
  NEED_MODEL();
  NEED_POSE_MODELS();
  GstHarness* h = fuseHarness("atlas-size=128");
  const cv::Mat empty(480, 640, CV_8UC3, cv::Scalar(40, 40, 40));
  gst_harness_set_src_caps_str(h, videoCaps(empty, 1).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(empty, 0, 1)), GST_FLOW_OK);
  gst_harness_push_event(h, gst_event_new_eos());
  EXPECT_EQ(gst_harness_try_pull(h), nullptr);
  const std::vector<std::string> errors = busMessages(h, GST_MESSAGE_ERROR);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("no usable photo"), std::string::npos) << errors[0];
  gst_harness_teardown(h);
}

TEST(UvTextureFuse, PropertiesAreChecked) {
  GstElement* e = gst_element_factory_make("uvtexturefuse", nullptr);
  ASSERT_NE(e, nullptr);
  g_object_set(e, "calibration", "/no/such/calibration.toml", "calibration-up", "x", nullptr);
  gchar* calibration = nullptr;
  gchar* up = nullptr;
  g_object_get(e, "calibration", &calibration, "calibration-up", &up, nullptr);
  EXPECT_STREQ(calibration, "");  // refused
  EXPECT_STREQ(up, "z");
  g_free(calibration);
  g_free(up);
  GParamSpecInt* size = G_PARAM_SPEC_INT(g_object_class_find_property(G_OBJECT_GET_CLASS(e), "atlas-size"));
  EXPECT_EQ(size->minimum, 64);
  EXPECT_EQ(size->maximum, 4096);
  gst_object_unref(e);
}

}  // namespace

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
