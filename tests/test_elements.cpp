// Element tests: GstHarness and real pipelines, asserting on what leaves the pads.
#include <gst/base/gstbasetransform.h>
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include <nlohmann/json.hpp>

#include "body/model_file.h"
#include "body/obj_export.h"
#include "bodyposestream.h"
#include "fit/pose_fitter.h"
#include "fit/pose_prior.h"
#include "footcontactsmeta.h"
#include "imagejointsmeta.h"
#include "motion/json_skeleton.h"
#include "skeleton/retarget.h"
#include "motion/motion_stream.h"
#include "plugin.h"
#include "skeleton/bones.h"
#include "skeletonstream.h"
#include "gst_helpers.h"
#include "test_data.h"

using namespace at;

namespace {

// Pushes a whole file into a harness in 4 KiB buffers, then EOS.
void pushFile(GstHarness* h, const std::string& path) {
  const std::string text = readText(path);
  for (std::size_t i = 0; i < text.size(); i += 4096) {
    const std::string part = text.substr(i, 4096);
    ASSERT_EQ(gst_harness_push(h, gst_buffer_new_memdup(part.data(), part.size())), GST_FLOW_OK);
  }
  ASSERT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));
}

Skeleton skeletonOf(GstBuffer* b, const char* layout) {
  Skeleton s;
  std::string why;
  EXPECT_TRUE(at_skeleton_from_buffer(b, jointLayout(layout), s, why)) << why;
  return s;
}

std::string bytesOf(const std::vector<GstBuffer*>& v) {
  std::string s;
  for (auto* b : v) {
    GstMapInfo m;
    gst_buffer_map(b, &m, GST_MAP_READ);
    s.append(reinterpret_cast<const char*>(m.data), m.size);
    gst_buffer_unmap(b, &m);
  }
  return s;
}

Eigen::Vector3d feetMid(const Skeleton& s) {
  return 0.5 * (s.position[s.layout->indexOf(Landmark::LAnkle)] + s.position[s.layout->indexOf(Landmark::RAnkle)]);
}

}  // namespace

TEST(MotionParse, EmitsTimedSkeletonFrames) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  GstHarness* h = gst_harness_new("motionparse");
  gst_harness_set_src_caps_str(h, "application/x-bvh");
  pushFile(h, walk);
  auto out = pullAll(h);
  ASSERT_EQ(out.size(), 994u);
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  AtSkeletonFormat f;
  ASSERT_TRUE(at_skeleton_format_from_caps(caps, f));
  gst_caps_unref(caps);
  EXPECT_EQ(f.layout->name, "smpl-24");
  EXPECT_EQ(f.fps_n, 120);
  EXPECT_EQ(f.fps_d, 1);
  for (std::size_t k = 0; k < out.size(); k += 97) {
    EXPECT_EQ(GST_BUFFER_PTS(out[k]), gst_util_uint64_scale(k, GST_SECOND, 120));
    EXPECT_EQ(GST_BUFFER_PTS(out[k]) + GST_BUFFER_DURATION(out[k]), gst_util_uint64_scale(k + 1, GST_SECOND, 120));
    EXPECT_EQ(gst_buffer_get_size(out[k]), 24u * AT_SKELETON_JOINT_BYTES);
  }
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(out[0], GST_BUFFER_FLAG_DISCONT));
  // The frames are the library's frames.
  const SkeletonSequence seq = readMotionFile(walk, {});
  const Skeleton s = skeletonOf(out[500], "smpl-24");
  for (int j = 0; j < s.size(); ++j) EXPECT_LT((s.position[j] - seq.frames[500].position[j]).norm(), 1e-5);
  unrefAll(out);
  gst_harness_teardown(h);
}

TEST(MotionParse, AnswersTheDurationQuery) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  GstElement* p = gst_parse_launch(("filesrc location=" + walk + " ! motionparse ! fakesink").c_str(), nullptr);
  gst_element_set_state(p, GST_STATE_PAUSED);
  ASSERT_EQ(gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND), GST_STATE_CHANGE_SUCCESS);
  gint64 duration = 0;
  ASSERT_TRUE(gst_element_query_duration(p, GST_FORMAT_TIME, &duration));
  EXPECT_NEAR(duration / 1e9, 994 / 120.0, 1e-6);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}

TEST(MotionParse, LayoutAndFrameRateProperties) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  GstHarness* h = gst_harness_new_parse("motionparse layout=h36m-17 framerate=30/1");
  gst_harness_set_src_caps_str(h, "application/x-bvh");
  pushFile(h, walk);
  auto out = pullAll(h);
  // 994 frames at 120 fps last 8.283 s: 249 frames at 30 fps (the last at 8.267 s).
  EXPECT_EQ(out.size(), 249u);
  EXPECT_EQ(GST_BUFFER_PTS(out[10]), gst_util_uint64_scale(10, GST_SECOND, 30));
  EXPECT_EQ(gst_buffer_get_size(out[0]), 17u * AT_SKELETON_JOINT_BYTES);
  // Frame 10 at 30 fps is source frame 40.
  MotionReadOptions o;
  o.layout = &jointLayout("h36m-17");
  const SkeletonSequence seq = readMotionFile(walk, o);
  const Skeleton s = skeletonOf(out[10], "h36m-17");
  EXPECT_LT((s.position[0] - seq.frames[40].position[0]).norm(), 1e-5);
  unrefAll(out);
  gst_harness_teardown(h);
}

TEST(MotionParse, DownstreamCapsChooseLayoutAndRate) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  GstHarness* h = gst_harness_new_parse("motionparse ! capsfilter caps=\"application/x-skeleton,layout=coco-17,framerate=60/1\"");
  gst_harness_set_src_caps_str(h, "application/x-bvh");
  pushFile(h, walk);
  auto out = pullAll(h);
  EXPECT_EQ(out.size(), 497u);  // 994 frames at 120 fps -> 60 fps
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(gst_buffer_get_size(out[0]), 17u * AT_SKELETON_JOINT_BYTES);
  EXPECT_EQ(GST_BUFFER_PTS(out[10]), gst_util_uint64_scale(10, GST_SECOND, 60));
  unrefAll(out);
  gst_harness_teardown(h);
}

TEST(MotionParse, TrcAndJsonInputs) {
  AT_DATA_FILE(trc, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100.trc");
  GstHarness* h = gst_harness_new("motionparse");
  gst_harness_set_src_caps_str(h, "application/x-trc");
  pushFile(h, trc);
  auto out = pullAll(h);
  EXPECT_EQ(out.size(), 100u);
  unrefAll(out);
  gst_harness_teardown(h);

  const JointLayout& l = jointLayout("coco-17");
  Skeleton s(l);
  for (int j = 0; j < l.size(); ++j) {
    s.position[j] = Eigen::Vector3d(j, 2 * j, 3 * j);
    s.confidence[j] = 1;
  }
  const std::string json = jsonSequenceHeader(l, SkeletonSpace::World, 25) + jsonSequenceFrame(s, true) +
                           jsonSequenceFrame(s, false) + jsonSequenceFooter();
  h = gst_harness_new_parse("motionparse layout=coco-17");
  gst_harness_set_src_caps_str(h, "application/x-skeleton-json");
  gst_harness_push(h, gst_buffer_new_memdup(json.data(), json.size()));
  gst_harness_push_event(h, gst_event_new_eos());
  out = pullAll(h);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(GST_BUFFER_DURATION(out[0]), GST_SECOND / 25);
  EXPECT_LT((skeletonOf(out[1], "coco-17").position[16] - s.position[16]).norm(), 1e-5);
  unrefAll(out);
  gst_harness_teardown(h);
}

TEST(MotionParse, BadFilesPostAnErrorNamingFileAndLine) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  std::string text = readText(walk);
  // Cut a value out of the motion line of frame 3 (line 188 is frame 0).
  std::size_t start = 0;
  for (int l = 1; l < 191; ++l) start = text.find('\n', start) + 1;
  text.erase(start, text.find(' ', start) + 1 - start);
  const std::string bad = writeTemp("bad_walk.bvh", text);
  std::string err = runLaunch("filesrc location=" + bad + " ! motionparse ! fakesink");
  EXPECT_NE(err.find("bad_walk.bvh:191"), std::string::npos) << err;
  EXPECT_NE(err.find("frame 3"), std::string::npos) << err;

  const std::string empty = writeTemp("empty.bvh", "");
  err = runLaunch("filesrc location=" + empty + " ! motionparse ! fakesink");
  EXPECT_NE(err.find("empty"), std::string::npos) << err;
  const std::string junk = writeTemp("junk.bvh", std::string(5000, 'x'));
  err = runLaunch("filesrc location=" + junk + " ! motionparse ! fakesink");
  EXPECT_NE(err.find("not a BVH"), std::string::npos) << err;
  const std::string cut = writeTemp("cut.bvh", readText(walk).substr(0, 200000));
  err = runLaunch("filesrc location=" + cut + " ! motionparse ! fakesink");
  EXPECT_NE(err.find("cut.bvh"), std::string::npos) << err;
}

TEST(MotionParse, TypefindersRecogniseMotionFiles) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  AT_DATA_FILE(trc, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100.trc");
  for (auto [file, type] : {std::pair{walk, "application/x-bvh"}, std::pair{trc, "application/x-trc"}}) {
    GstElement* p = gst_parse_launch(("filesrc location=" + file + " ! typefind name=tf ! fakesink").c_str(), nullptr);
    ASSERT_NE(p, nullptr);
    gst_element_set_state(p, GST_STATE_PAUSED);
    gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND);
    GstElement* tf = gst_bin_get_by_name(GST_BIN(p), "tf");
    GstCaps* caps = nullptr;
    g_object_get(tf, "caps", &caps, nullptr);
    ASSERT_NE(caps, nullptr);
    EXPECT_STREQ(gst_structure_get_name(gst_caps_get_structure(caps, 0)), type);
    gst_caps_unref(caps);
    gst_object_unref(tf);
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  }
  // And the autoplugging line works: decodebin finds motionparse.
  const std::string out = writeTemp("decodebin.json", "");
  EXPECT_EQ(runLaunch("filesrc location=" + walk + " ! decodebin caps=application/x-skeleton ! motionenc ! filesink location=" + out), "");
  EXPECT_EQ(parseJsonSequence(readText(out), out).frames.size(), 994u);
}

class SkelRetargetHarness : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string walk = dataDir() + "/mocap/cmu/131_01.bvh";
    if (!fileExists(walk)) GTEST_SKIP() << "test data missing: " << walk;
    seq_ = readMotionFile(walk, {});
    h_ = gst_harness_new_parse("skelretarget start-position=0,0 foot-lock=false");
    gst_harness_set_src_caps_str(h_, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  }
  void TearDown() override {
    if (h_) gst_harness_teardown(h_);
  }
  // Pushes source frame k and returns the output's feet midpoint distance from the origin.
  double push(int k, bool discont = false) {
    GstBuffer* b = at_skeleton_buffer_new(seq_.frames[k]);
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(k, GST_SECOND, 120);
    GST_BUFFER_DURATION(b) = GST_SECOND / 120;
    if (discont) GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
    EXPECT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h_);
    const Eigen::Vector3d m = feetMid(skeletonOf(out, "smpl-24"));
    gst_buffer_unref(out);
    return std::hypot(m.x(), m.z());
  }
  double walkTo(int k) {
    double d = 0;
    for (int i = 0; i <= k; ++i) d = push(i);
    return d;
  }
  SkeletonSequence seq_;
  GstHarness* h_ = nullptr;
};

// The walk starts at the chosen point and moves away from it; each reset starts it there again.
TEST_F(SkelRetargetHarness, ResetOnDiscont) {
  EXPECT_LT(push(0), 1e-6);
  EXPECT_GT(walkTo(600), 0.5);
  EXPECT_LT(push(601, true), 1e-6);
  EXPECT_GT(push(602), 0.0);
}

TEST_F(SkelRetargetHarness, ResetOnSegment) {
  EXPECT_GT(walkTo(600), 0.5);
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_harness_push_event(h_, gst_event_new_segment(&seg));
  EXPECT_LT(push(601), 1e-6);
}

TEST_F(SkelRetargetHarness, ResetOnFlushStop) {
  EXPECT_GT(walkTo(600), 0.5);
  gst_harness_push_event(h_, gst_event_new_flush_start());
  gst_harness_push_event(h_, gst_event_new_flush_stop(TRUE));
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_harness_push_event(h_, gst_event_new_segment(&seg));
  EXPECT_LT(push(601), 1e-6);
}

TEST_F(SkelRetargetHarness, ResetOnReady) {
  EXPECT_GT(walkTo(600), 0.5);
  gst_element_set_state(h_->element, GST_STATE_READY);
  gst_element_set_state(h_->element, GST_STATE_PLAYING);
  gst_harness_set_src_caps_str(h_, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  EXPECT_LT(push(601), 1e-6);
}

TEST(SkelRetarget, InvalidTargetsFailWithTheReason) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  std::string err = runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-skeleton=/no/such.bvh ! fakesink");
  EXPECT_NE(err.find("/no/such.bvh"), std::string::npos) << err;
  err = runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget bone-lengths=left_kneee=0.4 ! fakesink");
  EXPECT_NE(err.find("left_kneee"), std::string::npos) << err;
  // Names of another layout than the stream's are refused when the caps arrive.
  err = runLaunch("filesrc location=" + walk + " ! motionparse layout=h36m-17 ! skelretarget bone-lengths=left_knee=0.4 ! fakesink");
  EXPECT_NE(err.find("left_knee"), std::string::npos) << err;
  // Valid explicit lengths run and are applied.
  const std::string out = writeTemp("lengths.json", "");
  err = runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget bone-lengths=left_knee=0.5,left_ankle=0.45 ! "
                  "motionenc ! filesink location=" + out);
  EXPECT_EQ(err, "");
  const SkeletonSequence seq = parseJsonSequence(readText(out), out);
  const BoneLengths b = measureBoneLengths(seq.frames[300]);
  EXPECT_NEAR(b.length[seq.layout->indexOf("left_knee")], 0.5, 1e-5);
  EXPECT_NEAR(b.length[seq.layout->indexOf("left_ankle")], 0.45, 1e-5);
}

TEST(SkelRetarget, BrokenBuffersAreErrorsOrWarningsNotCrashes) {
  GstHarness* h = gst_harness_new("skelretarget");
  gst_harness_set_src_caps_str(h, "application/x-skeleton, layout=h36m-17, joints=17, space=world, framerate=30/1");
  // NaN joints are missing joints.
  std::vector<float> values(17 * 4, 0.5f);
  for (int j = 0; j < 17; ++j) values[4 * j + 1] = 1.0f - 0.05f * j;
  values[4 * 12] = NAN;
  EXPECT_EQ(gst_harness_push(h, gst_buffer_new_memdup(values.data(), values.size() * 4)), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(h);
  EXPECT_EQ(skeletonOf(out, "h36m-17").confidence[12], 0.0);
  gst_buffer_unref(out);
  // A buffer of the wrong size is an error.
  EXPECT_EQ(gst_harness_push(h, gst_buffer_new_memdup(values.data(), 40)), GST_FLOW_ERROR);
  gst_harness_teardown(h);
}

TEST(MotionEnc, JsonAndBvhFromAHarness) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  MotionReadOptions o;
  o.layout = &jointLayout("h36m-17");
  const SkeletonSequence seq = readMotionFile(walk, o);
  for (const char* format : {"json", "bvh"}) {
    SCOPED_TRACE(format);
    GstHarness* h = gst_harness_new_parse((std::string("motionenc format=") + format).c_str());
    gst_harness_set_src_caps_str(h, "application/x-skeleton, layout=h36m-17, joints=17, space=world, framerate=120/1");
    for (const auto& f : seq.frames) gst_harness_push(h, at_skeleton_buffer_new(f));
    gst_harness_push_event(h, gst_event_new_eos());
    auto out = pullAll(h);
    const std::string text = bytesOf(out);
    unrefAll(out);
    gst_harness_teardown(h);
    MotionReadOptions back = o;
    back.restFrame = RestFrame::Keep;
    const std::string path = writeTemp(std::string("enc.") + format, text);
    const SkeletonSequence got = readMotionFile(path, back);
    ASSERT_EQ(got.frames.size(), seq.frames.size());
    EXPECT_DOUBLE_EQ(got.fps, 120.0);
    if (std::string(format) == "json")
      for (int j = 0; j < 17; ++j) EXPECT_LT((got.frames[77].position[j] - seq.frames[77].position[j]).norm(), 1e-5);
  }
}

TEST(Pipeline, RetargetCmuWalkToBvhFile) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  AT_DATA_FILE(tpose, "makehuman/makehuman/data/poses/tpose.bvh");
  const std::string out = writeTemp("walk_mh.bvh", "");
  EXPECT_EQ(runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-skeleton=" + tpose +
                      " ! motionenc format=bvh ! filesink location=" + out),
            "");
  MotionReadOptions o;
  o.restFrame = RestFrame::Keep;
  const SkeletonSequence got = readMotionFile(out, o);
  ASSERT_EQ(got.frames.size(), 994u);  // the seeked-back frame count is right
  const BoneLengths target = measureBoneLengths(readMotionFrame(tpose, 0));
  for (int f : {0, 400, 993}) {
    const BoneLengths b = measureBoneLengths(got.frames[f]);
    for (int j = 0; j < b.layout->size(); ++j)
      if (target.known[j]) EXPECT_NEAR(b.length[j], target.length[j], 2e-5) << b.layout->joints[j];
  }
}

class SmplPoseGenHarness : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* m = std::getenv("ACTIONTRANSFER_MODEL");
    if (!m || !fileExists(m)) GTEST_SKIP() << "no body model";
    AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
    model_ = std::make_unique<BodyModel>(loadBodyModel(m));
    // The element uses the built prior when there is one; the reference fits must too.
    const char* p = std::getenv("ACTIONTRANSFER_PRIOR");
    if (p && fileExists(p)) prior_ = std::make_unique<PosePrior>(loadPosePrior(p));
    PoseFitter fitter(*model_, model_->defaultShape());
    RetargetOptions o;
    o.targetBranches = true;
    Retargeter r(fitter.restSkeleton(), o);
    const SkeletonSequence seq = readMotionFile(walk);
    for (const auto& f : seq.frames) frames_.push_back(r.process(f, 1.0 / 120));
    h_ = gst_harness_new("smplposegen");
    gst_harness_set_src_caps_str(h_, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  }
  void TearDown() override {
    if (h_) gst_harness_teardown(h_);
  }
  AtBodyPoseFrame push(int k, bool discont = false, GstBuffer** keep = nullptr) {
    GstBuffer* b = at_skeleton_buffer_new(frames_[k]);
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(k, GST_SECOND, 120);
    if (discont) GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
    EXPECT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h_);
    AtBodyPoseFrame f;
    EXPECT_TRUE(at_body_pose_from_buffer(out, static_cast<int>(model_->shapeParameters.size()), f));
    if (keep) *keep = out;
    else gst_buffer_unref(out);
    return f;
  }
  // The pose a fresh fitter gives for frame k (what must come out right after a reset).
  AtBodyPoseFrame fresh(int k) {
    PoseFitOptions o;
    o.prior = prior_.get();
    PoseFitter f(*model_, model_->defaultShape(), o);
    const PoseFit fit = f.fit(frames_[k]);
    AtBodyPoseFrame out;
    out.rotations = fit.pose;
    out.translation = fit.translation;
    return out;
  }
  static double differ(const AtBodyPoseFrame& a, const AtBodyPoseFrame& b) {
    double d = (a.translation - b.translation).norm();
    for (int j = 0; j < kBodyJoints; ++j) d = std::max(d, (a.rotations[j] - b.rotations[j]).norm());
    return d;
  }
  void walkTo(int k) {
    for (int i = 0; i <= k; ++i) push(i);
  }
  std::unique_ptr<BodyModel> model_;
  std::unique_ptr<PosePrior> prior_;
  std::vector<Skeleton> frames_;
  GstHarness* h_ = nullptr;
};

TEST_F(SmplPoseGenHarness, WarmStartIsVisibleAndDiscontResetsIt) {
  walkTo(300);
  EXPECT_GT(differ(push(301), fresh(301)), 1e-4);  // the temporal term is at work
  EXPECT_LT(differ(push(302, true), fresh(302)), 1e-5);
}

TEST_F(SmplPoseGenHarness, SegmentFlushAndReadyReset) {
  walkTo(200);
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_harness_push_event(h_, gst_event_new_segment(&seg));
  EXPECT_LT(differ(push(201), fresh(201)), 1e-5);
  walkTo(100);
  gst_harness_push_event(h_, gst_event_new_flush_start());
  gst_harness_push_event(h_, gst_event_new_flush_stop(TRUE));
  gst_harness_push_event(h_, gst_event_new_segment(&seg));
  EXPECT_LT(differ(push(101), fresh(101)), 1e-5);
  walkTo(50);
  gst_element_set_state(h_->element, GST_STATE_READY);
  gst_element_set_state(h_->element, GST_STATE_PLAYING);
  gst_harness_set_src_caps_str(h_, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  EXPECT_LT(differ(push(51), fresh(51)), 1e-5);
}

TEST_F(SmplPoseGenHarness, FrameWithoutAPersonHoldsThePoseAndIsMarked) {
  const AtBodyPoseFrame before = push(10);
  Skeleton empty(jointLayout("smpl-24"));
  GstBuffer* b = at_skeleton_buffer_new(empty);
  ASSERT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(h_);
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(out, GST_BUFFER_FLAG_GAP));
  AtBodyPoseFrame held;
  ASSERT_TRUE(at_body_pose_from_buffer(out, static_cast<int>(model_->shapeParameters.size()), held));
  gst_buffer_unref(out);
  EXPECT_LT(differ(held, before), 1e-6);
}

namespace {
// A camera 4 m in front of a point, looking along -Z (world +Y up).
Camera cameraFacing(const Eigen::Vector3d& point) {
  Camera c;
  c.width = 1280, c.height = 720;
  c.K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  c.R = Eigen::Vector3d(1, -1, -1).asDiagonal();
  c.t = -c.R * (point + Eigen::Vector3d(0, 0, 4));
  return c;
}
Skeleton projected(const Camera& c, const Skeleton& s) {
  Skeleton out = s;
  for (int j = 0; j < s.size(); ++j) out.position[j] << c.project(s.position[j]), 0;
  return out;
}
double pixelRms(const Camera& c, const JointPositions& joints, const Skeleton& image) {
  double sum = 0;
  for (int j = 0; j < kBodyJoints; ++j) sum += (c.project(joints[j]) - image.position[j].head<2>()).squaredNorm();
  return std::sqrt(sum / kBodyJoints);
}
}  // namespace

// Image joints carried with the skeletons (poseestimate's, eq. 10) bring the fitted body onto the
// pixels where the 3D joints are off along the camera's view (image-weight=0.1); by default they
// are left out.
TEST_F(SmplPoseGenHarness, ImageJointsCarriedWithTheSkeletonsPullTheFitOntoThePixels) {
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.04);
  double with = 0, without = 0;
  g_object_set(h_->element, "image-weight", 0.1, nullptr);
  GstHarness* plain = gst_harness_new_parse("smplposegen");
  gst_harness_set_src_caps_str(plain, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  for (int k = 300; k < 360; ++k) {
    const Camera c = cameraFacing(frames_[k].position[0]);
    const Skeleton image = projected(c, frames_[k]);
    Skeleton noisy = frames_[k];
    for (auto& p : noisy.position) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    std::array<AtBodyPoseFrame, 2> got;
    GstHarness* hs[2] = {h_, plain};
    for (int e = 0; e < 2; ++e) {
      GstBuffer* b = at_skeleton_buffer_new(noisy);
      at_buffer_add_image_joints_meta(b, c, image);
      ASSERT_EQ(gst_harness_push(hs[e], b), GST_FLOW_OK);
      GstBuffer* out = gst_harness_pull(hs[e]);
      ASSERT_TRUE(at_body_pose_from_buffer(out, static_cast<int>(model_->shapeParameters.size()), got[e]));
      gst_buffer_unref(out);
    }
    with += pixelRms(c, got[0].joints, image);
    without += pixelRms(c, got[1].joints, image);
  }
  gst_harness_teardown(plain);
  std::printf("image joints: %.1f px RMS with, %.1f px without\n", with / 60, without / 60);
  EXPECT_LT(with, 0.6 * without);
}

// skelretarget moves the camera of the image joints with the body it re-anchors, so the
// retargeted joints still project onto the source's pixels; kept in place, the camera stays.
TEST_F(SkelRetargetHarness, TheImageJointsCameraMovesWithTheBody) {
  const Camera c = cameraFacing(seq_.frames[100].position[0]);
  for (int k = 100; k < 110; ++k) {
    GstBuffer* b = at_skeleton_buffer_new(seq_.frames[k]);
    const Skeleton image = projected(c, seq_.frames[k]);
    at_buffer_add_image_joints_meta(b, c, image);
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(k, GST_SECOND, 120);
    ASSERT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h_);
    const Skeleton moved = skeletonOf(out, "smpl-24");
    const AtImageJointsMeta* m = at_buffer_get_image_joints_meta(out);
    ASSERT_NE(m, nullptr);
    EXPECT_GT((moved.position[0] - seq_.frames[k].position[0]).norm(), 0.1);  // re-anchored at 0,0
    double worst = 0;
    for (int j = 0; j < moved.size(); ++j)
      worst = std::max(worst, (m->camera->project(moved.position[j]) - image.position[j].head<2>()).norm());
    EXPECT_LT(worst, 0.5) << "frame " << k;
    gst_buffer_unref(out);
  }
  GstHarness* keep = gst_harness_new_parse("skelretarget trajectory=keep start-position=\"\"");
  gst_harness_set_src_caps_str(keep, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  GstBuffer* b = at_skeleton_buffer_new(seq_.frames[100]);
  at_buffer_add_image_joints_meta(b, c, projected(c, seq_.frames[100]));
  ASSERT_EQ(gst_harness_push(keep, b), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(keep);
  const AtImageJointsMeta* m = at_buffer_get_image_joints_meta(out);
  ASSERT_NE(m, nullptr);
  EXPECT_LT((m->camera->t - c.t).norm() + (m->camera->R - c.R).norm(), 1e-12);
  gst_buffer_unref(out);
  gst_harness_teardown(keep);
}

// The feet a source says planted (poseestimate's AtFootContactsMeta) are the ones held: a second
// of the walk with the left foot said planted throughout keeps that ankle where it was.
TEST_F(SkelRetargetHarness, TheSourcesFootContactsAreHeld) {
  const auto run = [&](bool said) {
    GstHarness* h = gst_harness_new_parse("skelretarget start-position=0,0");
    gst_harness_set_src_caps_str(h, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
    std::vector<Eigen::Vector3d> ankles;
    for (int k = 100; k < 220; ++k) {
      GstBuffer* b = at_skeleton_buffer_new(seq_.frames[k]);
      GST_BUFFER_PTS(b) = gst_util_uint64_scale(k, GST_SECOND, 120);
      if (said) at_buffer_add_foot_contacts_meta(b, FootContacts{{true, false}});
      EXPECT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
      GstBuffer* out = gst_harness_pull(h);
      ankles.push_back(skeletonOf(out, "smpl-24").position[jointLayout("smpl-24").indexOf("left_ankle")]);
      gst_buffer_unref(out);
    }
    gst_harness_teardown(h);
    return (ankles.back() - ankles.front()).norm();
  };
  EXPECT_GT(run(false), 0.1) << "the walk's left foot swings in this second";
  EXPECT_LT(run(true), 0.01);
}

// The feet skelretarget held leave with the buffer (for smplposegen to keep them there): those
// it detected itself on a motion file's walk, each foot planted in some frames and not in others.
TEST_F(SkelRetargetHarness, TheFeetItHeldLeaveWithTheBuffer) {
  GstHarness* h = gst_harness_new_parse("skelretarget start-position=0,0");
  gst_harness_set_src_caps_str(h, "application/x-skeleton, layout=smpl-24, joints=24, space=world, framerate=120/1");
  int planted[2] = {0, 0}, frames = 0;
  for (int k = 0; k < 480; ++k) {
    GstBuffer* b = at_skeleton_buffer_new(seq_.frames[k]);
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(k, GST_SECOND, 120);
    ASSERT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h);
    const AtFootContactsMeta* m = at_buffer_get_foot_contacts_meta(out);
    ASSERT_NE(m, nullptr) << "frame " << k;
    planted[0] += m->planted[0], planted[1] += m->planted[1], ++frames;
    gst_buffer_unref(out);
  }
  gst_harness_teardown(h);
  for (int side = 0; side < 2; ++side) {
    EXPECT_GT(planted[side], frames / 5) << "side " << side;
    EXPECT_LT(planted[side], frames) << "side " << side;
  }
}

TEST(Pipeline, MocapToBodyPosesJson) {
  const char* m = std::getenv("ACTIONTRANSFER_MODEL");
  if (!m || !fileExists(m)) GTEST_SKIP() << "no body model";
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  const std::string out = writeTemp("poses.json", "");
  EXPECT_EQ(runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen ! motionenc ! "
                      "filesink location=" + out),
            "");
  const auto frames = readPoseJson(out);
  ASSERT_EQ(frames.size(), 994u);
  // The exported joints are where the model puts them for the exported pose.
  const BodyModel model = loadBodyModel(m);
  const JointPositions rest = regressJoints(model, shapedVertices(model, model.defaultShape()));
  const auto doc = nlohmann::json::parse(readText(out));
  const auto& f500 = doc["frames"][500];
  const PosedSkeleton posed = forwardKinematics(model, rest, frames[500].rotations, frames[500].translation);
  for (int j = 0; j < kBodyJoints; ++j)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(f500["joints"][j][c].get<double>(), posed.joints[j][c], 1e-5);
  // A bad model path is an error that names it.
  EXPECT_NE(runLaunch("filesrc location=" + walk + " ! motionparse ! smplposegen model=/no/model.atbm ! fakesink").find("/no/model.atbm"),
            std::string::npos);
}

// Every element's properties are usable from code (C, Python through PyGObject) as from
// gst-launch: a nick and a blurb, a range or an enum, a default inside it, and the default is what
// a new element reports.
TEST(Elements, EveryPropertyHasANickABlurbARangeAndItsDefault) {
  for (const char* name : {"motionparse", "motionenc", "skelretarget", "smplposegen", "smplrender", "poseestimate",
                           "skeletonoverlay", "uvtexturefuse"}) {
    GstElement* e = gst_element_factory_make(name, nullptr);
    ASSERT_NE(e, nullptr) << name;
    guint n = 0;
    GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
    int own = 0;
    for (guint i = 0; i < n; ++i) {
      GParamSpec* p = specs[i];
      if (p->owner_type == GST_TYPE_OBJECT || p->owner_type == G_TYPE_OBJECT || p->owner_type == GST_TYPE_ELEMENT ||
          p->owner_type == GST_TYPE_BASE_TRANSFORM)
        continue;  // GStreamer's own (name, parent, qos)
      ++own;
      const std::string where = std::string(name) + "." + p->name;
      EXPECT_TRUE(g_param_spec_get_nick(p) && *g_param_spec_get_nick(p) && std::string(g_param_spec_get_nick(p)) != p->name)
          << where << ": no nick";
      const char* blurb = g_param_spec_get_blurb(p);
      EXPECT_TRUE(blurb && std::strlen(blurb) > 10) << where << ": no blurb";
      if (!(p->flags & G_PARAM_READABLE)) continue;
      const GValue* def = g_param_spec_get_default_value(p);
      EXPECT_FALSE(g_param_value_validate(p, const_cast<GValue*>(def))) << where << ": the default is outside the range";
      GValue now = G_VALUE_INIT;
      g_value_init(&now, p->value_type);
      g_object_get_property(G_OBJECT(e), p->name, &now);
      EXPECT_EQ(g_param_values_cmp(p, &now, def), 0) << where << ": a new element does not report the default";
      g_value_unset(&now);
      if (G_IS_PARAM_SPEC_DOUBLE(p)) {
        const auto* d = G_PARAM_SPEC_DOUBLE(p);
        EXPECT_TRUE(d->minimum > -G_MAXDOUBLE || d->maximum < G_MAXDOUBLE) << where << ": no range";
      }
      if (G_IS_PARAM_SPEC_INT(p)) {
        const auto* d = G_PARAM_SPEC_INT(p);
        EXPECT_TRUE(d->minimum > G_MININT || d->maximum < G_MAXINT) << where << ": no range";
      }
    }
    EXPECT_GT(own, 0) << name;
    std::printf("%s: %d properties checked\n", name, own);
    g_free(specs);
    gst_object_unref(e);
  }
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
