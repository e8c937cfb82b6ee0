#include <gtest/gtest.h>

#include <set>

#include "skeleton/layout.h"
#include "skeleton/skeleton.h"

using namespace at;

TEST(Layouts, EveryLayoutIsATreeWithUniqueNames) {
  for (const JointLayout* l : allJointLayouts()) {
    SCOPED_TRACE(l->name);
    std::set<std::string> names(l->joints.begin(), l->joints.end());
    EXPECT_EQ(static_cast<int>(names.size()), l->size());
    int roots = 0;
    for (int j = 0; j < l->size(); ++j) {
      if (l->parents[j] < 0) ++roots;
      // Walking up from any joint reaches the root without a cycle.
      int steps = 0;
      for (int p = j; p >= 0; p = l->parents[p]) ASSERT_LT(++steps, 100);
      ASSERT_LT(l->parents[j], l->size());
    }
    EXPECT_EQ(roots, 1);
  }
}

TEST(Layouts, SmplAndH36mFollowTheDesign) {
  const JointLayout& smpl = jointLayout("smpl-24");
  EXPECT_EQ(smpl.size(), 24);
  EXPECT_EQ(smpl.joints[15], "head");
  EXPECT_EQ(smpl.parents, (std::vector<int>{-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21}));
  const JointLayout& h36m = jointLayout("h36m-17");
  EXPECT_EQ(h36m.joints,
            (std::vector<std::string>{"Hip", "RHip", "RKnee", "RFoot", "LHip", "LKnee", "LFoot", "Spine", "Thorax",
                                      "Neck/Nose", "Head", "LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow",
                                      "RWrist"}));
  EXPECT_EQ(h36m.parents, (std::vector<int>{-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 8, 11, 12, 8, 14, 15}));
  EXPECT_EQ(jointLayout("coco-17").size(), 17);
  EXPECT_EQ(jointLayout("body-25").size(), 25);
  EXPECT_EQ(jointLayout("blazepose-33").size(), 33);
  EXPECT_EQ(jointLayout("cmu-31").size(), 31);
  EXPECT_THROW(jointLayout("smpl-25"), std::invalid_argument);
}

// A plausible standing smpl-24 skeleton with distinct positions.
static Skeleton standing() {
  const JointLayout& l = jointLayout("smpl-24");
  Skeleton s(l);
  const double p[24][3] = {{0, 0.95, 0},      {0.09, 0.86, 0},   {-0.09, 0.86, 0},  {0, 1.06, -0.02},
                           {0.1, 0.47, 0.01}, {-0.1, 0.47, 0.01}, {0, 1.2, 0.0},    {0.1, 0.08, -0.03},
                           {-0.1, 0.08, -0.03}, {0, 1.26, 0.01},  {0.12, 0.02, 0.1}, {-0.12, 0.02, 0.1},
                           {0, 1.47, -0.01},  {0.07, 1.39, 0},   {-0.07, 1.39, 0},  {0, 1.58, 0.04},
                           {0.18, 1.41, -0.01}, {-0.18, 1.41, -0.01}, {0.25, 1.15, -0.02}, {-0.25, 1.15, -0.02},
                           {0.28, 0.9, 0.02}, {-0.28, 0.9, 0.02}, {0.29, 0.82, 0.03}, {-0.29, 0.82, 0.03}};
  for (int j = 0; j < 24; ++j) {
    s.position[j] = Eigen::Vector3d(p[j][0], p[j][1], p[j][2]);
    s.confidence[j] = 1.0;
  }
  return s;
}

TEST(Layouts, ConversionRoundTripKeepsSharedJoints) {
  const Skeleton s = standing();
  for (const JointLayout* other : allJointLayouts()) {
    SCOPED_TRACE(other->name);
    const Skeleton there = convertLayout(s, *other);
    const Skeleton back = convertLayout(there, s.layout[0]);
    // A joint whose landmark the other layout has directly comes back unchanged.
    for (int j = 0; j < s.size(); ++j) {
      const Landmark l = s.layout->landmarks[j];
      if (other->indexOf(l) < 0) continue;
      EXPECT_GT(back.confidence[j], 0.0) << s.layout->joints[j];
      EXPECT_LT((back.position[j] - s.position[j]).norm(), 1e-12) << s.layout->joints[j];
    }
  }
}

TEST(Layouts, DerivedJointsAndMissingJoints) {
  // COCO has no pelvis: the pelvis of h36m is the mean of the hips.
  Skeleton coco(jointLayout("coco-17"));
  for (int j = 0; j < coco.size(); ++j) {
    coco.position[j] = Eigen::Vector3d(j * 0.1, 1.0 + j * 0.01, 0);
    coco.confidence[j] = 0.9;
  }
  const Skeleton h = convertLayout(coco, jointLayout("h36m-17"));
  const Eigen::Vector3d mid = 0.5 * (coco.position[11] + coco.position[12]);
  EXPECT_LT((h.position[0] - mid).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(h.confidence[0], 0.9);
  // h36m cannot give eyes or ears: confidence 0 in coco.
  const Skeleton c = convertLayout(h, jointLayout("coco-17"));
  EXPECT_EQ(c.confidence[coco.layout->indexOf("left_eye")], 0.0);
  EXPECT_EQ(c.confidence[coco.layout->indexOf("right_ear")], 0.0);
  EXPECT_GT(c.confidence[coco.layout->indexOf("left_knee")], 0.0);
  // A missing hip leaves the pelvis missing, not guessed.
  coco.confidence[11] = 0.0;
  EXPECT_EQ(convertLayout(coco, jointLayout("h36m-17")).confidence[0], 0.0);
}
