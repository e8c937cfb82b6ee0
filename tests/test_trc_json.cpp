#include <gtest/gtest.h>

#include "common/error.h"
#include "motion/json_skeleton.h"
#include "motion/motion_stream.h"
#include "test_data.h"

using namespace at;

namespace {
std::string trc(const std::string& units, const std::string& rows, int frames = 2) {
  return "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
         "50\t50\t" + std::to_string(frames) + "\t4\t" + units + "\t50\t0\t2\n"
         "Frame#\tTime\tLHip\t\t\tLKnee\t\t\tLAnkle\t\t\tRAnkle\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\tX4\tY4\tZ4\n\n" + rows;
}

std::string errorOf(const std::string& text) {
  try {
    readMotionFile(writeTemp("bad.trc", text), {});
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Trc, ReadsMarkersUnitsAndRate) {
  const std::string rows =
      "1\t0.00\t100\t900\t0\t100\t500\t0\t100\t80\t0\t-100\t80\t0\n"
      "2\t0.02\t100\t900\t10\t100\t500\t10\t\t\t\t-100\t80\t10\n";
  const SkeletonSequence seq = readMotionFile(writeTemp("mm.trc", trc("mm", rows)), {});
  ASSERT_EQ(seq.frames.size(), 2u);
  EXPECT_DOUBLE_EQ(seq.fps, 50.0);
  const Skeleton& s = seq.frames[0];
  const int knee = s.layout->indexOf("left_knee"), ankle = s.layout->indexOf("left_ankle");
  EXPECT_LT((s.position[knee] - Eigen::Vector3d(0.1, 0.5, 0)).norm(), 1e-12);  // millimetres -> metres
  // An empty marker is missing in that frame, not zero.
  EXPECT_GT(seq.frames[0].confidence[ankle], 0.0);
  EXPECT_EQ(seq.frames[1].confidence[ankle], 0.0);
  // Joints the file cannot give have confidence 0.
  EXPECT_EQ(s.confidence[s.layout->indexOf("head")], 0.0);
}

TEST(Trc, ZUpFilesAreTurnedToYUp) {
  const std::string rows =
      "1\t0.00\t0.1\t0\t0.9\t0.1\t0\t0.5\t0.1\t0\t0.08\t-0.1\t0\t0.08\n"
      "2\t0.02\t0.1\t0\t0.9\t0.1\t0\t0.5\t0.1\t0\t0.08\t-0.1\t0\t0.08\n";
  const Skeleton s = readMotionFrame(writeTemp("zup.trc", trc("m", rows)), 0);
  EXPECT_NEAR(s.position[s.layout->indexOf("left_knee")].y(), 0.5, 1e-12);
  EXPECT_NEAR(s.position[s.layout->indexOf("left_hip")].y(), 0.9, 1e-12);
}

TEST(Trc, Pose2SimFilesRead) {
  AT_DATA_FILE(raw, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100.trc");
  AT_DATA_FILE(lstm, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth_LSTM.trc");
  for (const auto& f : {raw, lstm}) {
    SCOPED_TRACE(f);
    MotionReadOptions o;
    o.layout = &jointLayout("body-25");
    const SkeletonSequence seq = readMotionFile(f, o);
    ASSERT_EQ(seq.frames.size(), 100u);
    EXPECT_DOUBLE_EQ(seq.fps, 60.0);
    const Skeleton& s = seq.frames[0];
    const double stature = s.position[s.layout->indexOf("Nose")].y() - s.position[s.layout->indexOf("LHeel")].y();
    EXPECT_GT(stature, 1.4);
    EXPECT_LT(stature, 2.0);
    EXPECT_GT(s.confidence[s.layout->indexOf("LBigToe")], 0.0);
  }
}

TEST(Trc, BadInputNamesTheLine) {
  const std::string good = "1\t0.00\t100\t900\t0\t100\t500\t0\t100\t80\t0\t-100\t80\t0\n"
                           "2\t0.02\t100\t900\t0\t100\t500\t0\t100\t80\t0\t-100\t80\t0\n";
  EXPECT_EQ(errorOf(trc("mm", good)), "");
  std::string e = errorOf(trc("mm", good.substr(0, good.find('\n') + 1)));
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  e = errorOf(trc("mm", "1\t0.00\t100\tabc\t0\t100\t500\t0\t100\t80\t0\t-100\t80\t0\n" + good.substr(good.find('\n') + 1)));
  EXPECT_NE(e.find(":7:"), std::string::npos) << e;
  EXPECT_NE(e.find("'abc'"), std::string::npos) << e;
  e = errorOf(trc("furlong", good));
  EXPECT_NE(e.find("Units"), std::string::npos) << e;
  e = errorOf(trc("mm", "1\t0.00\t100\t900\t0\t100\t500\t0\t100\t80\t0\t-100\t80\t0\t1\t2\t3\n"));
  EXPECT_NE(e.find("fields"), std::string::npos) << e;
  e = errorOf(trc("mm", good, 0).substr(0, 40));
  EXPECT_FALSE(e.empty());
}

TEST(Json, WriteReadRoundTrip) {
  const JointLayout& l = jointLayout("h36m-17");
  std::string text = jsonSequenceHeader(l, SkeletonSpace::World, 59.94);
  std::vector<Skeleton> frames;
  for (int f = 0; f < 3; ++f) {
    Skeleton s(l);
    for (int j = 0; j < l.size(); ++j) {
      s.position[j] = Eigen::Vector3d(0.01 * j + f, 1.0 - 0.05 * j, 0.25 * f);
      s.confidence[j] = j == 5 ? 0.0 : 0.75;
    }
    text += jsonSequenceFrame(s, f == 0);
    frames.push_back(s);
  }
  text += jsonSequenceFooter();
  const SkeletonSequence seq = parseJsonSequence(text, "x.json");
  EXPECT_EQ(seq.layout, &l);
  EXPECT_DOUBLE_EQ(seq.fps, 59.94);
  ASSERT_EQ(seq.frames.size(), 3u);
  for (int f = 0; f < 3; ++f)
    for (int j = 0; j < l.size(); ++j) {
      EXPECT_LT((seq.frames[f].position[j] - frames[f].position[j]).norm(), 1e-6);
      EXPECT_DOUBLE_EQ(seq.frames[f].confidence[j], frames[f].confidence[j]);
    }
  // Read as another layout through the file reader.
  MotionReadOptions o;
  o.layout = &jointLayout("smpl-24");
  const SkeletonSequence smpl = readMotionFile(writeTemp("seq.json", text), o);
  EXPECT_EQ(smpl.frames.size(), 3u);
  EXPECT_EQ(smpl.frames[0].layout->name, "smpl-24");
}

TEST(Json, BadInputSaysWhere) {
  auto err = [](const std::string& t) {
    try {
      parseJsonSequence(t, "bad.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("{\"layout\": \"smpl-24\",\n \"fps\": 30,\n \"frames\": [ [1, 2 }").find("bad.json:3"), std::string::npos);
  EXPECT_NE(err("{\"layout\": \"smpl-99\", \"fps\": 30, \"frames\": []}").find("unknown layout"), std::string::npos);
  EXPECT_NE(err("{\"layout\": \"coco-17\", \"fps\": 30, \"frames\": []}").find("no frames"), std::string::npos);
  EXPECT_NE(err("{\"layout\": \"coco-17\", \"fps\": 30, \"frames\": [[[0,0,0,1]]]}").find("frame 0"), std::string::npos);
  EXPECT_NE(err("{\"layout\": \"coco-17\", \"fps\": -1, \"frames\": []}").find("fps"), std::string::npos);
  EXPECT_NE(err("[1,2,3]").find("JSON object"), std::string::npos);
}
