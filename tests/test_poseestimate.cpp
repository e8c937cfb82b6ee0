// poseestimate and skeletonoverlay: GstHarness and real pipelines on the shared photos and videos,
// asserting on what leaves the pads.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "coco_pck.h"
#include "gst_helpers.h"
#include "footcontactsmeta.h"
#include "imagejointsmeta.h"
#include "plugin.h"
#include "posemeta.h"
#include "skeleton/layout.h"
#include "skeletonstream.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {


cv::Mat skierRgb(nlohmann::json* annotation = nullptr) {
  const std::string dir = dataDir() + "/images/coco_skier";
  cv::Mat rgb;
  cv::cvtColor(cv::imread(dir + "/000000000785.jpg"), rgb, cv::COLOR_BGR2RGB);
  if (annotation) {
    std::ifstream in(dir + "/000000000785_annotations.json");
    *annotation = nlohmann::json::parse(in)["annotations"][0];
  }
  return rgb;
}

}  // namespace

TEST(PoseEstimate, SkierAsCocoImageSkeletonMatchesTheAnnotation) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  nlohmann::json a;
  const cv::Mat rgb = skierRgb(&a);
  GstHarness* h = gst_harness_new("poseestimate");
  gst_harness_set_sink_caps_str(h, "application/x-skeleton,layout=coco-17,space=image");
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, 0)), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(h);
  Skeleton s;
  std::string why;
  ASSERT_TRUE(at_skeleton_from_buffer(out, jointLayout("coco-17"), s, why)) << why;
  EXPECT_FALSE(GST_BUFFER_FLAG_IS_SET(out, GST_BUFFER_FLAG_GAP));
  EXPECT_EQ(GST_BUFFER_PTS(out), 0u);
  gst_buffer_unref(out);
  std::array<Eigen::Vector2d, 17> points;
  std::array<bool, 17> found;
  for (int j = 0; j < 17; ++j) points[j] = s.position[j].head<2>(), found[j] = s.confidence[j] > 0;
  EXPECT_GE(cocoPck(a, points, found, 0.1), 0.85);
  gst_harness_teardown(h);
}

TEST(PoseEstimate, WorldSkeletonStandsUpAndEmptyFramesAreGaps) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const cv::Mat rgb = skierRgb();
  GstHarness* h = gst_harness_new("poseestimate");
  gst_harness_set_sink_caps_str(h, "application/x-skeleton,layout=smpl-24");  // space from the property: world
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, 0)), GST_FLOW_OK);
  const cv::Mat black(rgb.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(black, 1)), GST_FLOW_OK);
  const JointLayout& smpl = jointLayout("smpl-24");
  Skeleton s;
  std::string why;
  GstBuffer* first = gst_harness_pull(h);
  ASSERT_TRUE(at_skeleton_from_buffer(first, smpl, s, why)) << why;
  const auto y = [&](const char* joint) { return s.position[smpl.indexOf(joint)].y(); };
  EXPECT_GT(y("head"), y("neck"));
  EXPECT_GT(y("neck"), y("pelvis"));
  EXPECT_GT(y("pelvis"), y("left_knee"));
  EXPECT_GT(y("left_knee"), y("left_ankle"));
  // In the world: standing on the floor (the lower foot at y = 0 in the first frame).
  EXPECT_GT(y("pelvis"), 0.6);
  EXPECT_NEAR(std::min(y("left_ankle"), y("right_ankle")), 0.08, 0.08);
  gst_buffer_unref(first);
  GstBuffer* second = gst_harness_pull(h);
  ASSERT_TRUE(at_skeleton_from_buffer(second, smpl, s, why)) << why;
  EXPECT_TRUE(s.empty());
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(second, GST_BUFFER_FLAG_GAP));
  gst_buffer_unref(second);
  gst_harness_teardown(h);
}

TEST(PoseEstimate, WorldFramesComeOutTheLagLaterInOrderAndTheLatencySaysSo) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const cv::Mat rgb = skierRgb();
  GstHarness* h = gst_harness_new("poseestimate");
  g_object_set(h->element, "trajectory-lag", 100u, nullptr);
  gst_harness_set_sink_caps_str(h, "application/x-skeleton,layout=blazepose-33");
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  // 30 frames/s: frame 0 waits until frame 3 (100 ms later) is in.
  for (int i = 0; i < 3; ++i) ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, i)), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_buffers_received(h), 0u) << "frames given before the lag passed";
  for (int i = 3; i < 6; ++i) ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, i)), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_buffers_received(h), 3u);
  EXPECT_GE(gst_harness_query_latency(h), 100 * GST_MSECOND) << "the lag is not in the LATENCY answer";
  // The end of the stream gives what was held: every frame once, in order, with its own time.
  ASSERT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));
  ASSERT_EQ(gst_harness_buffers_received(h), 6u);
  for (int i = 0; i < 6; ++i) {
    GstBuffer* b = gst_harness_pull(h);
    EXPECT_EQ(GST_BUFFER_PTS(b), static_cast<GstClockTime>(i * GST_SECOND / 30));
    EXPECT_FALSE(GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_GAP));
    EXPECT_NE(at_buffer_get_image_joints_meta(b), nullptr);
    EXPECT_NE(at_buffer_get_foot_contacts_meta(b), nullptr) << "the feet it saw planted, for skelretarget";
    gst_buffer_unref(b);
  }
  gst_harness_teardown(h);

  // trajectory-lag=0: each frame at once.
  h = gst_harness_new("poseestimate");
  g_object_set(h->element, "trajectory-lag", 0u, nullptr);
  gst_harness_set_sink_caps_str(h, "application/x-skeleton,layout=blazepose-33");
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, 0)), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_buffers_received(h), 1u);
  gst_harness_teardown(h);
}

TEST(PoseEstimate, VideoPassesThroughWithThePoseMeta) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const cv::Mat rgb = skierRgb();
  GstHarness* h = gst_harness_new_parse("poseestimate mask=blazepose ! skeletonoverlay");
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, 0)), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(h);
  const AtPoseMeta* meta = at_buffer_get_pose_meta(out);
  ASSERT_TRUE(meta && meta->pose);
  EXPECT_TRUE(meta->pose->found);
  EXPECT_EQ(meta->pose->mask.size(), cv::Size(rgb.cols, rgb.rows));
  // The overlay drew on the frame: pixels changed at the landmarks, not far from them.
  GstMapInfo m;
  gst_buffer_map(out, &m, GST_MAP_READ);
  const cv::Mat drawn(rgb.rows, rgb.cols, CV_8UC3, m.data);
  const Eigen::Vector3d nose = meta->pose->image[0];
  const cv::Vec3b a = drawn.at<cv::Vec3b>(cvRound(nose.y()), cvRound(nose.x())), b = rgb.at<cv::Vec3b>(cvRound(nose.y()), cvRound(nose.x()));
  EXPECT_NE(a, b);
  EXPECT_EQ(drawn.at<cv::Vec3b>(5, 5), rgb.at<cv::Vec3b>(5, 5));
  std::system("mkdir -p test-output");
  cv::Mat bgr;
  cv::cvtColor(drawn, bgr, cv::COLOR_RGB2BGR);
  cv::imwrite("test-output/poseestimate_skier_overlay.png", bgr);
  gst_buffer_unmap(out, &m);
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

// A skeleton a frame: a renderer further on that prefers another rate (it tells a motion file's
// reader the rate it draws) does not change the rate poseestimate's skeletons say they come at.
TEST(PoseEstimate, SkeletonsKeepTheVideosRateWhateverDownstreamPrefers) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  const cv::Mat rgb = skierRgb();
  GstHarness* h = gst_harness_new_parse("poseestimate layout=smpl-24 ! smplposegen");
  // The harness's sink prefers 10 poses/s (first), and takes any rate.
  gst_harness_set_sink_caps_str(h, "application/x-body-pose, framerate=(fraction)10/1; application/x-body-pose");
  gst_harness_set_src_caps_str(h, videoCaps(rgb, 30).c_str());
  ASSERT_EQ(gst_harness_push(h, rgbBuffer(rgb, 0, 30)), GST_FLOW_OK);
  ASSERT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));  // the trajectory's lag holds the frame till then
  std::vector<GstBuffer*> out = pullAll(h);
  EXPECT_EQ(out.size(), 1u);
  unrefAll(out);
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  ASSERT_TRUE(caps);
  gint n = 0, d = 0;
  ASSERT_TRUE(gst_structure_get_fraction(gst_caps_get_structure(caps, 0), "framerate", &n, &d));
  EXPECT_EQ(n * 1.0 / d, 30.0);
  gst_caps_unref(caps);
  gst_harness_teardown(h);
}

// The mask the meta carries, pushed through "poseestimate PROPERTIES" on the skier; the bus's
// warnings counted.
cv::Mat skierMetaMask(const cv::Mat& rgb, const std::string& properties, int* warnings = nullptr) {
  GstHarness* h = gst_harness_new_parse(("poseestimate " + properties).c_str());
  GstBus* own = gst_bus_new();  // so that the warnings posted can be read, from the start on
  gst_element_set_bus(h->element, own);
  gst_object_unref(own);
  gst_element_set_state(h->element, GST_STATE_READY);
  gst_harness_play(h);
  gst_harness_set_src_caps_str(h, videoCaps(rgb).c_str());
  EXPECT_EQ(gst_harness_push(h, rgbBuffer(rgb, 0)), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(h);
  const AtPoseMeta* meta = out ? at_buffer_get_pose_meta(out) : nullptr;
  cv::Mat mask = meta && meta->pose ? meta->pose->mask.clone() : cv::Mat();
  if (out) gst_buffer_unref(out);
  if (warnings) {
    *warnings = 0;
    GstBus* bus = gst_element_get_bus(h->element);
    while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING)) {
      ++*warnings;
      gst_message_unref(m);
    }
    if (bus) gst_object_unref(bus);
  }
  gst_harness_teardown(h);
  return mask;
}

// mask=matte: Robust Video Matting's matte of the skier, sharper than BlazePose's mask (mask=true
// still gives that one); without its model a warning, and BlazePose's mask.
TEST(PoseEstimate, MaskMatteIsSharperThanBlazePosesAndFallsBackWithAWarning) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  if (!fileExists(testPoseModelDir() + "/rvm.pb")) GTEST_SKIP() << "no rvm.pb (scripts/setup converts it)";
  const cv::Mat rgb = skierRgb();
  const cv::Mat blazepose = skierMetaMask(rgb, "tracking=false mask=true");
  const cv::Mat matte = skierMetaMask(rgb, "tracking=false mask=matte");
  ASSERT_EQ(blazepose.size(), rgb.size());
  ASSERT_EQ(matte.size(), rgb.size());
  const auto softShare = [](const cv::Mat& m) {
    return static_cast<double>(cv::countNonZero((m > 0.1) & (m < 0.9))) / std::max(1, cv::countNonZero(m > 0.5));
  };
  const double overlap = static_cast<double>(cv::countNonZero((matte > 0.5) & (blazepose > 0.5))) /
                         std::max(1, cv::countNonZero((matte > 0.5) | (blazepose > 0.5)));
  std::printf("skier: matte's soft edge %.3f of its area, BlazePose's %.3f; IoU between them %.3f\n", softShare(matte),
              softShare(blazepose), overlap);
  EXPECT_LT(softShare(matte), softShare(blazepose));
  EXPECT_GT(overlap, 0.8);
  // A model folder with BlazePose and without the matting model.
  const std::string folder = writeTemp("no_matte_models", "");
  std::filesystem::remove(folder);
  std::filesystem::create_directory(folder);
  for (const char* f : {"blazepose-full.pb", "blazepose-lite.pb", "blazepose-detector.pb"})
    std::filesystem::copy_file(testPoseModelDir() + "/" + f, folder + "/" + f, std::filesystem::copy_options::overwrite_existing);
  int warnings = 0;
  const cv::Mat fallback = skierMetaMask(rgb, "tracking=false mask=matte model-dir=" + folder, &warnings);
  EXPECT_EQ(warnings, 1);
  ASSERT_EQ(fallback.size(), rgb.size());
  EXPECT_EQ(cv::norm(fallback, blazepose, cv::NORM_INF), 0.0);
}

TEST(PoseEstimate, Sports2dVideoToSkeletonsAndOnToTheBodyModel) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  const std::string json = writeTemp("sports2d.json", "");
  ASSERT_EQ(runLaunch("filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate ! motionenc ! "
                      "filesink location=" + json, 280),
            "");
  const auto doc = nlohmann::json::parse(readText(json));
  ASSERT_EQ(doc["frames"].size(), 230u);
  EXPECT_EQ(doc["layout"], "blazepose-33");
  int withPerson = 0;
  for (const auto& f : doc["frames"]) {
    double sum = 0;
    for (const auto& j : f) sum += j[3].get<double>();
    withPerson += sum > 0;
  }
  // The man followed from the start is unseen upside down in his backflip (about 15% of the
  // clip): those frames are gaps, never the woman walking past.
  EXPECT_GE(withPerson, 0.8 * 230) << withPerson;
  // Retargeted onto the body model's skeleton, every frame with a person stays one (hidden feet
  // included: skelretarget needs both ankles).
  const std::string retargeted = writeTemp("sports2d_retargeted.json", "");
  ASSERT_EQ(runLaunch("filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate ! skelretarget ! "
                      "motionenc ! filesink location=" + retargeted, 280),
            "");
  int retargetedWithPerson = 0;
  const auto retargetedDoc = nlohmann::json::parse(readText(retargeted));
  for (const auto& f : retargetedDoc["frames"]) {
    double sum = 0;
    for (const auto& j : f) sum += j[3].get<double>();
    retargetedWithPerson += sum > 0;
  }
  EXPECT_EQ(retargetedWithPerson, withPerson);
  // The product's job from video: retarget, fit the body, render it.
  const char* model = std::getenv("ACTIONTRANSFER_MODEL");
  if (!model || !fileExists(model)) return;
  EXPECT_EQ(runLaunch("filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate ! "
                      "skelretarget target-model=default ! smplposegen ! smplrender ! "
                      "video/x-raw,width=160,height=120 ! fakesink", 280),
            "");
}

// A phone's portrait video (Pose2Sim cam02, 1080x1920) read as the decoder gives it, in I420
// (converted in poseestimate, without a videoconvert's new RGB buffer each frame), and in RGB from
// videoconvert: the same landmarks in every frame.
TEST(PoseEstimate, APhoneVideoInI420GivesWhatItsRgbGives) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam02.mp4");
  auto landmarks = [&](const std::string& format) {
    const std::string json = writeTemp("phone_" + format + ".json", "");
    const std::string error =
        runLaunch("filesrc location=" + video + " ! decodebin ! videoconvert ! video/x-raw,format=" + format +
                      " ! poseestimate ! application/x-skeleton,space=image,layout=blazepose-33 ! motionenc ! filesink "
                      "location=" + json,
                  120);
    EXPECT_EQ(error, "") << format;
    return error.empty() ? nlohmann::json::parse(readText(json))["frames"] : nlohmann::json::array();
  };
  const nlohmann::json rgb = landmarks("RGB"), i420 = landmarks("I420");
  ASSERT_EQ(rgb.size(), 100u);
  int found = 0;
  for (const auto& f : i420) found += f[0][3].get<double>() > 0;
  EXPECT_GE(found, 95);
  EXPECT_EQ(i420, rgb);
}

TEST(PoseEstimate, MissingModelsFailNamingTheFile) {
  AT_DATA_FILE(video, "video/sports2d/demo.mp4");
  const std::string error = runLaunch("filesrc location=" + video +
                                      " ! decodebin ! videoconvert ! poseestimate model-dir=/no/models ! fakesink");
  EXPECT_NE(error.find("/no/models/blazepose-detector.pb"), std::string::npos) << error;
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
