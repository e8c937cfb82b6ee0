#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "common/error.h"
#include "motion/bvh.h"
#include "motion/bvh_mapping.h"
#include "motion/motion_stream.h"
#include "skeleton/retarget.h"
#include "test_data.h"

using namespace at;

namespace {
// A small biped: unusual channel orders, a position channel on a non-root joint, End Sites.
// Units are centimetres (stature ~170).
const char* kBiped = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Zrotation Yrotation
  JOINT LeftUpLeg
  {
    OFFSET 10 -5 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    JOINT LeftLeg
    {
      OFFSET 0 -42 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 15
        }
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -10 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightLeg
    {
      OFFSET 0 -42 0
      CHANNELS 4 Yposition Zrotation Xrotation Yrotation
      JOINT RightFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 15
        }
      }
    }
  }
  JOINT Spine
  {
    OFFSET 0 20 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Neck
    {
      OFFSET 0 30 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Head
      {
        OFFSET 0 10 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 18 0
        }
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 92 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
1 92 0 0 90 90 0 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
2 92 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
)";

BvhHierarchy parseAll(const std::string& text, long* frames = nullptr, std::size_t chunk = 0) {
  BvhStreamParser p("test.bvh");
  if (chunk == 0) {
    p.feed(text);
  } else {
    for (std::size_t i = 0; i < text.size(); i += chunk) p.feed(std::string_view(text).substr(i, chunk));
  }
  p.finish();
  if (frames) *frames = p.framesRead();
  return p.hierarchy();
}

// The error for a broken file: its message and line.
std::pair<std::string, int> errorOf(const std::string& text) {
  try {
    parseAll(text);
  } catch (const InputError& e) {
    return {e.what(), e.line()};
  }
  return {"", -1};
}

std::string replaceLine(std::string text, int line, const std::string& with) {
  std::size_t start = 0;
  for (int l = 1; l < line; ++l) start = text.find('\n', start) + 1;
  const std::size_t end = text.find('\n', start);
  return text.substr(0, start) + with + text.substr(end);
}
}  // namespace

TEST(Bvh, ParsesHierarchyChannelsAndEndSites) {
  long frames = 0;
  const BvhHierarchy h = parseAll(kBiped, &frames);
  EXPECT_EQ(frames, 3);
  EXPECT_EQ(h.channelCount, 6 + 3 + 3 + 3 + 3 + 4 + 3 + 3 + 3 + 3);
  EXPECT_NEAR(h.frameTime, 0.0333333, 1e-9);
  const int foot = h.indexOf("LeftFoot");
  ASSERT_GE(foot, 0);
  EXPECT_GE(h.indexOf("LeftFoot_end"), 0);
  EXPECT_TRUE(h.joints[h.indexOf("LeftFoot_end")].endSite);
  EXPECT_EQ(h.joints[h.indexOf("RightLeg")].channels.front(), BvhChannel::Yposition);
}

TEST(Bvh, ForwardKinematicsAppliesChannelsInFileOrder) {
  BvhStreamParser p("test.bvh");
  p.feed(kBiped);
  p.finish();
  const BvhHierarchy& h = p.hierarchy();
  std::vector<double> ch;
  ASSERT_TRUE(p.nextFrame(ch));
  auto pos = h.forwardKinematics(ch);
  // The position channel on RightLeg replaces its offset's y (-42 -> -42: unchanged).
  EXPECT_LT((pos[h.indexOf("RightFoot")] - Eigen::Vector3d(-10, 92 - 5 - 42 - 40, 0)).norm(), 1e-9);
  ASSERT_TRUE(p.nextFrame(ch));
  pos = h.forwardKinematics(ch);
  // Root order X Z Y with Z = 90, Y = 90: R = Rx(0) Rz(90) Ry(90). The spine (0, 20, 0) goes to Rz(90)(0,20,0) = (-20, 0, 0).
  const Eigen::Vector3d spine = pos[h.indexOf("Spine")] - pos[h.indexOf("Hips")];
  EXPECT_LT((spine - Eigen::Vector3d(-20, 0, 0)).norm(), 1e-9) << spine.transpose();
  // The hip offset (10, -5, 0): Ry(90) -> (0, -5, -10), then Rz(90) -> (5, 0, -10).
  const Eigen::Vector3d hip = pos[h.indexOf("LeftUpLeg")] - pos[h.indexOf("Hips")];
  EXPECT_LT((hip - Eigen::Vector3d(5, 0, -10)).norm(), 1e-9) << hip.transpose();
  EXPECT_DOUBLE_EQ(pos[h.indexOf("Hips")].x(), 1.0);
}

TEST(Bvh, StreamingInTinyChunksGivesTheSameFrames) {
  const std::string text = kBiped;
  long a = 0, b = 0;
  parseAll(text, &a, 0);
  parseAll(text, &b, 1);
  EXPECT_EQ(a, b);
  // CRLF line ends parse too.
  std::string crlf;
  for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  long c = 0;
  parseAll(crlf, &c, 7);
  EXPECT_EQ(c, 3);
}

TEST(Bvh, BadInputNamesTheLine) {
  const std::string good = kBiped;
  // Wrong channel count on a motion line (line 67 is the first frame).
  auto e = errorOf(replaceLine(good, 67, "0 92 0 0 0 0"));
  EXPECT_EQ(e.second, 67);
  EXPECT_NE(e.first.find("test.bvh:67"), std::string::npos) << e.first;
  EXPECT_NE(e.first.find("6 values"), std::string::npos) << e.first;
  // Non-numeric and non-finite values.
  e = errorOf(replaceLine(good, 68, "1 92 0 0 0 abc 90 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"));
  EXPECT_EQ(e.second, 68);
  EXPECT_NE(e.first.find("'abc'"), std::string::npos) << e.first;
  e = errorOf(replaceLine(good, 68, "1 92 0 0 0 nan 90 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"));
  EXPECT_EQ(e.second, 68);
  e = errorOf(replaceLine(good, 68, "1 92 0 0 0 inf 90 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"));
  EXPECT_EQ(e.second, 68);
  // Truncated: fewer frames than declared, and a file cut inside the hierarchy.
  e = errorOf(good.substr(0, good.rfind("2 92")));
  EXPECT_NE(e.first.find("truncated"), std::string::npos) << e.first;
  e = errorOf(good.substr(0, 300));
  EXPECT_NE(e.first.find("truncated"), std::string::npos) << e.first;
  // Zero frames, bad frame time, unknown channel, absurd sizes.
  e = errorOf(replaceLine(good, 65, "Frames: 0"));
  EXPECT_NE(e.first.find("no frames"), std::string::npos) << e.first;
  EXPECT_EQ(e.second, 65);
  e = errorOf(replaceLine(good, 66, "Frame Time: -1"));
  EXPECT_NE(e.first.find("frame time"), std::string::npos) << e.first;
  e = errorOf(replaceLine(good, 5, "  CHANNELS 6 Xposition Yposition Zposition Xrotation Zrotation Wrotation"));
  EXPECT_EQ(e.second, 5);
  EXPECT_NE(e.first.find("Wrotation"), std::string::npos) << e.first;
  e = errorOf(replaceLine(good, 5, "  CHANNELS 60 Xposition"));
  EXPECT_EQ(e.second, 5);
  e = errorOf(replaceLine(good, 65, "Frames: 99999999999"));
  EXPECT_NE(e.first.find("absurd"), std::string::npos) << e.first;
  e = errorOf(replaceLine(good, 4, "  OFFSET 0 1e300 0"));
  EXPECT_NE(e.first.find("absurd"), std::string::npos) << e.first;
  // Unbalanced braces.
  e = errorOf(replaceLine(good, 63, "  {"));
  EXPECT_FALSE(e.first.empty());
  // More lines than declared.
  e = errorOf(good + "3 92 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 -42 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n");
  EXPECT_NE(e.first.find("more motion lines"), std::string::npos) << e.first;
  // Not a BVH at all.
  e = errorOf("hello\nworld\n");
  EXPECT_FALSE(e.first.empty());
  e = errorOf("");
  EXPECT_NE(e.first.find("empty"), std::string::npos) << e.first;
}

TEST(Bvh, DeeplyNestedHierarchyIsAnErrorNotACrash) {
  std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  for (int i = 0; i < 20000; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  auto e = errorOf(text);
  EXPECT_NE(e.first.find("10000 joints"), std::string::npos) << e.first;
}

TEST(Bvh, JointNameAliasesMapToTheSameLandmarks) {
  // The same skeleton with MotionBuilder, CMU-131, DAZ and Blender-style names.
  const std::vector<std::vector<std::string>> names = {
      {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot", "Spine", "Neck", "Head"},
      {"Hips", "LeftHip", "LeftKnee", "LeftAnkle", "RightHip", "RightKnee", "RightAnkle", "Chest", "lowerneck", "Head"},
      {"hip", "lThigh", "lShin", "lFoot", "rThigh", "rShin", "rFoot", "abdomen", "neck", "head"},
      {"pelvis", "thigh.L", "shin.L", "foot.L", "thigh.R", "shin.R", "foot.R", "spine", "neck", "head"},
  };
  const std::vector<std::string> original = names[0];
  std::vector<LandmarkSet> sets;
  for (const auto& n : names) {
    std::string text = kBiped;
    for (std::size_t k = 0; k < n.size(); ++k) {
      const std::string from = "T " + original[k] + "\n", to = "T " + n[k] + "\n";
      for (auto p = text.find(from); p != std::string::npos; p = text.find(from, p + to.size())) text.replace(p, from.size(), to);
    }
    BvhStreamParser p("alias.bvh");
    p.feed(text);
    p.finish();
    const BvhLandmarkMapping m = BvhLandmarkMapping::build(p.hierarchy(), "alias.bvh");
    std::vector<double> ch;
    p.nextFrame(ch);
    sets.push_back(m.landmarks(p.hierarchy().forwardKinematics(ch), 0.01));
  }
  for (Landmark l : {Landmark::LHip, Landmark::LKnee, Landmark::LAnkle, Landmark::RAnkle, Landmark::Neck, Landmark::Head,
                     Landmark::HeadTop, Landmark::LBigToe}) {
    ASSERT_TRUE(sets[0].has(l)) << landmarkName(l);
    for (std::size_t k = 1; k < sets.size(); ++k) {
      ASSERT_TRUE(sets[k].has(l)) << landmarkName(l) << " in name set " << k;
      EXPECT_LT((sets[k].at(l) - sets[0].at(l)).norm(), 1e-12) << landmarkName(l) << " in name set " << k;
    }
  }
  // Left is left: the left ankle is on +X in this file.
  EXPECT_GT(sets[0].at(Landmark::LAnkle).x(), 0.0);
}

TEST(Bvh, UnitsByMeasuredHeight) {
  // The biped's rest stature is 170 units: centimetres.
  const std::string path = writeTemp("biped.bvh", kBiped);
  const SkeletonSequence seq = readMotionFile(path, {});
  const Skeleton& s = seq.frames[0];
  const int head = s.layout->indexOf("head");
  EXPECT_NEAR(s.position[head].y(), (92 + 20 + 30 + 10) * 0.01, 1e-9);
  EXPECT_DOUBLE_EQ(seq.fps, 30.0);  // 0.0333333 s snaps to 30 fps
  // An explicit stature wins.
  MotionReadOptions o;
  o.stature = 1.0;
  const SkeletonSequence small = readMotionFile(path, o);
  EXPECT_NEAR(small.frames[0].position[head].y(), 152.0 / 170.0, 1e-6);
}

TEST(Bvh, AllCmuFilesGiveUprightHumans) {
  AT_DATA_FILE(manifest, "mocap/cmu/MANIFEST.txt");
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dataDir() + "/mocap/cmu")) {
    if (entry.path().extension() != ".bvh") continue;
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    const SkeletonSequence seq = readMotionFile(dataDir() + "/mocap/cmu/" + name, {});
    ASSERT_GT(seq.frames.size(), 100u);
    const Skeleton& s = seq.frames[seq.frames.size() / 2];
    const JointLayout& l = *s.layout;
    const double headY = s.position[l.indexOf("head")].y();
    const double footY = std::min(s.position[l.indexOf("left_ankle")].y(), s.position[l.indexOf("right_ankle")].y());
    EXPECT_GT(headY - footY, 0.9) << "head above the feet";
    EXPECT_LT(headY - footY, 2.1);
    // Legs of a human length, left and right alike.
    const auto leg = [&](const char* hip, const char* knee, const char* ankle) {
      return (s.position[l.indexOf(hip)] - s.position[l.indexOf(knee)]).norm() +
             (s.position[l.indexOf(knee)] - s.position[l.indexOf(ankle)]).norm();
    };
    const double left = leg("left_hip", "left_knee", "left_ankle"), right = leg("right_hip", "right_knee", "right_ankle");
    EXPECT_GT(left, 0.6);
    EXPECT_LT(left, 1.1);
    EXPECT_NEAR(left, right, 0.05);
    ++files;
  }
  EXPECT_EQ(files, 21);
}

TEST(Bvh, CmuTPoseAtFrameZeroIsDropped) {
  AT_DATA_FILE(walk, "mocap/cmu/02_01.bvh");
  AT_DATA_FILE(walk131, "mocap/cmu/131_01.bvh");
  EXPECT_EQ(readMotionFile(walk, {}).frames.size(), 343u);  // 344 lines, frame 0 is the T-pose
  EXPECT_EQ(readMotionFile(walk131, {}).frames.size(), 994u);  // no T-pose in this family
  MotionReadOptions keep;
  keep.restFrame = RestFrame::Keep;
  EXPECT_EQ(readMotionFile(walk, keep).frames.size(), 344u);
}

TEST(Bvh, MakeHumanZUpFileIsTurnedUpright) {
  AT_DATA_FILE(tpose, "makehuman/makehuman/data/poses/tpose.bvh");
  const Skeleton s = readMotionFrame(tpose, 0);
  const JointLayout& l = *s.layout;
  const double stature = s.position[l.indexOf("head")].y() - s.position[l.indexOf("left_ankle")].y();
  EXPECT_GT(stature, 1.2);
  EXPECT_LT(stature, 1.8);
  // T-pose: wrists at shoulder height, far apart.
  EXPECT_NEAR(s.position[l.indexOf("left_wrist")].y(), s.position[l.indexOf("left_shoulder")].y(), 0.05);
  EXPECT_GT(s.position[l.indexOf("left_wrist")].x() - s.position[l.indexOf("right_wrist")].x(), 1.0);
}

static double maxJointError(const SkeletonSequence& a, const SkeletonSequence& b) {
  double worst = 0;
  EXPECT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t f = 0; f < std::min(a.frames.size(), b.frames.size()); ++f)
    for (int j = 0; j < a.frames[f].size(); ++j)
      worst = std::max(worst, (a.frames[f].position[j] - b.frames[f].position[j]).norm());
  return worst;
}

static std::string writeBvh(const SkeletonSequence& seq) {
  BvhWriter w(seq.frames[0]);
  std::string text = w.header(1.0 / seq.fps, static_cast<long>(seq.frames.size()));
  for (const auto& f : seq.frames) text += w.motionLine(f) + "\n";
  return text;
}

// BVH keeps bone lengths fixed: skeletons with constant bones (rigid mocap read in its own layout,
// anything retargeted) come back exactly.
TEST(Bvh, RoundTripKeepsJointPositionsWithinAMillimetre) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  AT_DATA_FILE(mb, "mocap/cmu/02_01.bvh");
  std::vector<std::pair<std::string, SkeletonSequence>> cases;
  MotionReadOptions cmu;
  cmu.layout = &jointLayout("cmu-31");
  cases.push_back({"02_01 as cmu-31", readMotionFile(mb, cmu)});
  for (const char* layout : {"smpl-24", "h36m-17", "body-25"}) {
    MotionReadOptions o;
    o.layout = &jointLayout(layout);
    SkeletonSequence seq = readMotionFile(walk, o);
    BoneLengths target = measureBoneLengths(seq.frames[0]);
    for (auto& l : target.length) l *= 1.15;
    Retargeter r(target);
    for (auto& f : seq.frames) f = r.process(f, 1.0 / seq.fps);
    cases.push_back({std::string("131_01 retargeted in ") + layout, std::move(seq)});
  }
  for (const auto& [name, seq] : cases) {
    SCOPED_TRACE(name);
    const std::string path = writeTemp("roundtrip.bvh", writeBvh(seq));
    MotionReadOptions again;
    again.layout = seq.frames[0].layout;
    again.restFrame = RestFrame::Keep;
    again.metresPerUnit = 1.0;
    const SkeletonSequence back = readMotionFile(path, again);
    EXPECT_LT(maxJointError(seq, back), 1e-3);
    EXPECT_DOUBLE_EQ(back.fps, seq.fps);
  }
}
