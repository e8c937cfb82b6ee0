// Image joints in the fit on the video path (the paper's eq. 10): poseestimate carries each placed
// frame's image joints and camera; fitted to them too, the body rendered in the source camera
// lies over the person filmed (Pose2Sim, a camera on its own, silhouette IoU with the person).
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "bodyposestream.h"
#include "cli_run.h"
#include "footcontactsmeta.h"
#include "imagejointsmeta.h"
#include "plugin.h"
#include "skeletonstream.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {

struct Reprojection {
  int frames = 0, gaps = 0, withMeta = 0, gapsWithMeta = 0;
  std::vector<double> rms;  // pixels, per frame with a meta
};

// poseestimate's skeletons of a video and the image joints they carry: how far the carried
// camera projects the world joints from the carried pixels.
Reprojection reprojection(const std::string& video, const std::string& properties) {
  GError* error = nullptr;
  GstElement* p = gst_parse_launch(("filesrc location=" + video + " ! decodebin ! videoconvert ! poseestimate " + properties +
                                    " ! application/x-skeleton,space=world ! appsink name=sink sync=false").c_str(), &error);
  EXPECT_TRUE(p) << (error ? error->message : "");
  Reprojection r;
  if (!p) return r;
  GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  gst_element_set_state(p, GST_STATE_PLAYING);
  while (GstSample* sample = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    GstBuffer* b = gst_sample_get_buffer(sample);
    const bool gap = GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_GAP);
    const AtImageJointsMeta* m = at_buffer_get_image_joints_meta(b);
    r.frames++, r.gaps += gap, r.withMeta += m != nullptr, r.gapsWithMeta += gap && m;
    Skeleton world;
    std::string why;
    if (m && at_skeleton_from_buffer(b, *m->image->layout, world, why)) {
      double sum = 0;
      int n = 0;
      for (int j = 0; j < world.size(); ++j)
        if (world.valid(j) && m->image->valid(j)) {
          sum += (m->camera->project(world.position[j]) - m->image->position[j].head<2>()).squaredNorm();
          ++n;
        }
      if (n) r.rms.push_back(std::sqrt(sum / n));
    }
    gst_sample_unref(sample);
  }
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(p);
  return r;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double iouOf(const std::string& output) {
  const auto at = output.find("iou      body  render");
  return at == std::string::npos ? -1 : std::stod(output.substr(at + 26));
}

}  // namespace

TEST(VideoFit, PoseEstimateCarriesImageJointsWhereItsCameraProjectsTheSkeleton) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(calibration, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam01.mp4");
  // In the calibration's world, and in the world of the floor found from the feet.
  for (const std::string& properties : {"calibration=" + calibration + " camera=cam01", std::string()}) {
    const Reprojection r = reprojection(video, properties);
    EXPECT_EQ(r.frames, 100) << properties;
    EXPECT_EQ(r.withMeta, r.frames - r.gaps) << properties;  // every placed frame
    EXPECT_EQ(r.gapsWithMeta, 0) << properties;
    EXPECT_GE(r.withMeta, 95) << properties;
    const double px = median(r.rms);
    std::printf("%s: the carried camera projects the skeleton %.1f px from the image joints (median RMS)\n",
                properties.empty() ? "floor from the feet" : "calibrated", px);
    EXPECT_LT(px, 0.02 * 1920) << properties;  // placed to project there, up to BlazePose's own disagreement
  }
  // Hips-centred skeletons have no camera, so nothing to carry.
  const Reprojection centred = reprojection(video, "trajectory=false");
  EXPECT_EQ(centred.withMeta, 0);
}

TEST(VideoFit, ImageJointsBringTheRenderOntoThePersonInTheSourceCamera) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(calibration, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  const std::string p2s = dataDir() + "/multiview/pose2sim_single";
  // The man's appearance from frame 0 of the two other cameras (the evaluation protocol).
  const std::string dir = writeTemp("video_fit", "") + ".d";
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  for (const char* cam : {"cam02", "cam03"}) {
    cv::VideoCapture v(p2s + "/videos/" + cam + ".mp4");
    cv::Mat frame;
    ASSERT_TRUE(v.read(frame)) << cam;
    cv::imwrite(dir + "/" + cam + ".png", frame);
  }
  CliResult r = runCli("target " + dir + "/cam02.png " + dir + "/cam03.png --calibration " + calibration + " --atlas 256 -o " + dir +
                       "/man.target");
  ASSERT_EQ(r.code, 0) << r.output;
  // Fitted from cam01's video on its own, rendered into cam01: with and without the image joints.
  const std::string eval = "eval --target " + dir + "/man.target --motion " + p2s + "/videos/cam01.mp4 --calibration " + calibration +
                           " --camera cam01 --video " + p2s + "/videos/cam01.mp4 --frames 1-30";
  const CliResult with = runCli(eval + " --save-frames " + dir + "/with"), without = runCli(eval + " --image-weight 0");
  ASSERT_EQ(with.code, 0) << with.output;
  ASSERT_EQ(without.code, 0) << without.output;
  const double a = iouOf(with.output), b = iouOf(without.output);
  std::printf("cam01, frames 1-30: silhouette IoU %.3f with the image joints, %.3f with the 3D joints only\n", a, b);
  EXPECT_GT(a, b + 0.05) << with.output << without.output;
  EXPECT_GT(a, 0.65) << with.output;
  EXPECT_FALSE(cv::imread(dir + "/with/compare_0010.jpg").empty());  // to look at
  // The options are checked: a weight for a motion file, or out of range.
  r = runCli("eval --target " + dir + "/man.target --motion " + p2s + "/trc/S00_P00_T01_BalancingTrial_0-100.trc --calibration " +
             calibration + " --camera cam01 --video " + p2s + "/videos/cam01.mp4 --image-weight 1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--image-weight is for a video motion"), std::string::npos) << r.output;
  r = runCli(eval + " --image-weight -1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--image-weight: a number from 0 to 10"), std::string::npos) << r.output;
}

namespace {

// Per frame of a launch line's output: the smpl-24 joints (a skeleton stream's, or a body-pose
// stream's posed joints) and the feet its buffers say held.
struct Joints {
  std::vector<std::array<Eigen::Vector3d, 24>> frames;
  std::vector<std::array<bool, 2>> held;
};
Joints pullJoints(const std::string& line) {
  GError* error = nullptr;
  GstElement* p = gst_parse_launch((line + " ! appsink name=sink sync=false").c_str(), &error);
  EXPECT_TRUE(p) << (error ? error->message : "");
  Joints out;
  if (!p) return out;
  GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  gst_element_set_state(p, GST_STATE_PLAYING);
  while (GstSample* sample = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    GstBuffer* b = gst_sample_get_buffer(sample);
    const GstStructure* caps = gst_caps_get_structure(gst_sample_get_caps(sample), 0);
    std::array<Eigen::Vector3d, 24> joints;
    int shapes = 0;
    if (gst_structure_has_name(caps, AT_BODY_POSE_MEDIA_TYPE) && gst_structure_get_int(caps, "shapes", &shapes)) {
      AtBodyPoseFrame f;
      EXPECT_TRUE(at_body_pose_from_buffer(b, shapes, f));
      for (int j = 0; j < 24; ++j) joints[j] = f.joints[j];
    } else {
      Skeleton s;
      std::string why;
      EXPECT_TRUE(at_skeleton_from_buffer(b, jointLayout("smpl-24"), s, why)) << why;
      for (int j = 0; j < 24; ++j) joints[j] = s.position[j];
    }
    out.frames.push_back(joints);
    const AtFootContactsMeta* c = at_buffer_get_foot_contacts_meta(b);
    out.held.push_back({c && c->planted[0], c && c->planted[1]});
    gst_sample_unref(sample);
  }
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(p);
  return out;
}

double p95(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * v.size()))];
}

}  // namespace

// The whole chain onto another person, as transfer runs it (Pose2Sim cam02 onto the COCO skier):
// the body the output shows (smplposegen's) is as steady as the skeleton it was fitted to, which
// poseestimate and skelretarget steadied and whose feet they held. Fitted to BlazePose's 33
// landmarks with the source's pixels, on cam02 the body's pelvis accelerated 9x the skeleton's
// (95th percentile) and its held ankles slid 5-13 mm a frame.
TEST(VideoFit, OntoAnotherBodyTheFittedBodyIsAsSteadyAsItsSkeleton) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(photo, "images/coco_skier/000000000785.jpg");
  AT_DATA_FILE(calibration, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  const std::string target = writeTemp("skier", "") + ".target";
  const CliResult r = runCli("target " + photo + " --atlas 128 -o " + target);
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string retargeted = "filesrc location=" + dataDir() + "/multiview/pose2sim_single/videos/cam02.mp4 ! decodebin ! "
                                 "videoconvert ! poseestimate layout=smpl-24 calibration=" + calibration +
                                 " camera=cam02 ! skelretarget target=" + target + " fixed-point=pelvis";
  for (const char* trajectory : {"keep", "fit"}) {
    SCOPED_TRACE(trajectory);
    const std::string line = retargeted + " trajectory=" + trajectory;
    const Joints skeleton = pullJoints(line + " ! application/x-skeleton,layout=smpl-24");
    const Joints body = pullJoints(line + " ! smplposegen image-weight=0 target=" + target);
    ASSERT_EQ(skeleton.frames.size(), 100u);
    ASSERT_EQ(body.frames.size(), skeleton.frames.size());
    const auto pelvisAcceleration = [](const Joints& j) {
      std::vector<double> a;
      for (std::size_t i = 1; i + 1 < j.frames.size(); ++i)
        a.push_back((j.frames[i + 1][0] - 2 * j.frames[i][0] + j.frames[i - 1][0]).norm());
      return p95(a);
    };
    // The ankles' steps where skelretarget held the foot (in this frame and the one before).
    double slide = 0;
    int held = 0;
    for (std::size_t i = 1; i < body.frames.size(); ++i)
      for (int side = 0; side < 2; ++side)
        if (skeleton.held[i][side] && skeleton.held[i - 1][side]) {
          slide += (body.frames[i][7 + side] - body.frames[i - 1][7 + side]).norm();
          ++held;
        }
    ASSERT_GT(held, 40) << "feet held in the skeleton";
    slide /= held;
    const double skeletonAcceleration = pelvisAcceleration(skeleton), bodyAcceleration = pelvisAcceleration(body);
    std::printf("trajectory=%s: pelvis acceleration p95 %.1f mm/frame^2 (skeleton %.1f); held ankles slide %.1f mm/frame\n",
                trajectory, 1e3 * bodyAcceleration, 1e3 * skeletonAcceleration, 1e3 * slide);
    EXPECT_LT(bodyAcceleration, 1.3 * skeletonAcceleration + 0.001);
    EXPECT_LT(slide, 0.003);
  }
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
