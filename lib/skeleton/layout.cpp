#include "skeleton/layout.h"

#include <stdexcept>

namespace at {

namespace {
using L = Landmark;

JointLayout makeSmpl24() {
  return {"smpl-24",
          {"pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
           "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
           "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
           "left_wrist", "right_wrist", "left_hand", "right_hand"},
          {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21},
          {L::Pelvis, L::LHip, L::RHip, L::SpineLow, L::LKnee, L::RKnee, L::SpineMid, L::LAnkle,
           L::RAnkle, L::SpineHigh, L::LFoot, L::RFoot, L::Neck, L::LCollar, L::RCollar, L::Head,
           L::LShoulder, L::RShoulder, L::LElbow, L::RElbow, L::LWrist, L::RWrist, L::LHand,
           L::RHand}};
}

// The paper's 17-joint skeleton. "RFoot"/"LFoot" are the ankles, "Head" is the top of the head.
JointLayout makeH36m17() {
  return {"h36m-17",
          {"Hip", "RHip", "RKnee", "RFoot", "LHip", "LKnee", "LFoot", "Spine", "Thorax",
           "Neck/Nose", "Head", "LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist"},
          {-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 8, 11, 12, 8, 14, 15},
          {L::Pelvis, L::RHip, L::RKnee, L::RAnkle, L::LHip, L::LKnee, L::LAnkle, L::SpineMid,
           L::Neck, L::Nose, L::HeadTop, L::LShoulder, L::LElbow, L::LWrist, L::RShoulder,
           L::RElbow, L::RWrist}};
}

// COCO has no tree of its own; this one hangs everything off the left hip so that every
// keypoint is reachable and limbs are single chains.
JointLayout makeCoco17() {
  return {"coco-17",
          {"nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder",
           "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip",
           "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle"},
          {5, 0, 0, 1, 2, 11, 12, 5, 6, 7, 8, -1, 11, 11, 12, 13, 14},
          {L::Nose, L::LEye, L::REye, L::LEar, L::REar, L::LShoulder, L::RShoulder, L::LElbow,
           L::RElbow, L::LWrist, L::RWrist, L::LHip, L::RHip, L::LKnee, L::RKnee, L::LAnkle,
           L::RAnkle}};
}

JointLayout makeBody25() {
  return {"body-25",
          {"Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
           "MidHip", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar",
           "LEar", "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"},
          {1, 8, 1, 2, 3, 1, 5, 6, -1, 8, 9, 10, 8, 12, 13, 0, 0, 15, 16, 14, 19, 14, 11, 22, 11},
          {L::Nose, L::Neck, L::RShoulder, L::RElbow, L::RWrist, L::LShoulder, L::LElbow,
           L::LWrist, L::Pelvis, L::RHip, L::RKnee, L::RAnkle, L::LHip, L::LKnee, L::LAnkle,
           L::REye, L::LEye, L::REar, L::LEar, L::LBigToe, L::LSmallToe, L::LHeel, L::RBigToe,
           L::RSmallToe, L::RHeel}};
}

// BlazePose's 33 landmarks; like COCO, the tree is ours (rooted at the left hip).
JointLayout makeBlazepose33() {
  return {"blazepose-33",
          {"nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
           "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right",
           "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist",
           "right_wrist", "left_pinky", "right_pinky", "left_index", "right_index", "left_thumb",
           "right_thumb", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle",
           "right_ankle", "left_heel", "right_heel", "left_foot_index", "right_foot_index"},
          {11, 0, 1, 2, 0, 4, 5, 3, 6, 0, 0, 23, 24, 11, 12, 13, 14, 15, 16, 15, 16, 15, 16, -1,
           23, 23, 24, 25, 26, 27, 28, 27, 28},
          {L::Nose, L::LEyeInner, L::LEye, L::LEyeOuter, L::REyeInner, L::REye, L::REyeOuter,
           L::LEar, L::REar, L::MouthL, L::MouthR, L::LShoulder, L::RShoulder, L::LElbow,
           L::RElbow, L::LWrist, L::RWrist, L::LPinky, L::RPinky, L::LHandTip, L::RHandTip,
           L::LThumb, L::RThumb, L::LHip, L::RHip, L::LKnee, L::RKnee, L::LAnkle, L::RAnkle,
           L::LHeel, L::RHeel, L::LBigToe, L::RBigToe}};
}

// The CMU (cgspeed "MotionBuilder-friendly") 31-joint skeleton. Its helper joints (LHipJoint,
// LowerBack, ...) sit at their parent's position in the source files, so they share a landmark.
JointLayout makeCmu31() {
  return {"cmu-31",
          {"Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint",
           "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1",
           "Neck", "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
           "LeftFingerBase", "LeftHandIndex1", "LThumb", "RightShoulder", "RightArm",
           "RightForeArm", "RightHand", "RightFingerBase", "RightHandIndex1", "RThumb"},
          {-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 15, 13, 17, 18, 19, 20, 21, 20,
           13, 24, 25, 26, 27, 28, 27},
          {L::Pelvis, L::Pelvis, L::LHip, L::LKnee, L::LAnkle, L::LFoot, L::Pelvis, L::RHip,
           L::RKnee, L::RAnkle, L::RFoot, L::Pelvis, L::SpineMid, L::Neck, L::Neck, L::NeckMid,
           L::Head, L::Neck, L::LShoulder, L::LElbow, L::LWrist, L::LHand, L::LHandTip, L::LThumb,
           L::Neck, L::RShoulder, L::RElbow, L::RWrist, L::RHand, L::RHandTip, L::RThumb}};
}

std::vector<JointLayout> makeAll() {
  std::vector<JointLayout> v = {makeSmpl24(), makeH36m17(), makeCoco17(),
                                makeBody25(), makeBlazepose33(), makeCmu31()};
  for (const auto& l : v) {
    if (l.joints.size() != l.parents.size() || l.joints.size() != l.landmarks.size())
      throw std::logic_error("joint layout table " + l.name + " has mismatched columns");
  }
  return v;
}

const std::vector<JointLayout>& layouts() {
  static const std::vector<JointLayout> all = makeAll();
  return all;
}
}  // namespace

int JointLayout::root() const {
  for (int i = 0; i < size(); ++i)
    if (parents[i] < 0) return i;
  return -1;
}

int JointLayout::indexOf(std::string_view joint) const {
  for (int i = 0; i < size(); ++i)
    if (joints[i] == joint) return i;
  return -1;
}

int JointLayout::indexOf(Landmark l) const {
  for (int i = 0; i < size(); ++i)
    if (landmarks[i] == l) return i;
  return -1;
}

std::vector<std::vector<int>> JointLayout::children() const {
  std::vector<std::vector<int>> c(joints.size());
  for (int i = 0; i < size(); ++i)
    if (parents[i] >= 0) c[parents[i]].push_back(i);
  return c;
}

const JointLayout* findJointLayout(std::string_view name) {
  for (const auto& l : layouts())
    if (l.name == name) return &l;
  return nullptr;
}

const JointLayout& jointLayout(std::string_view name) {
  if (const JointLayout* l = findJointLayout(name)) return *l;
  throw std::invalid_argument("unknown joint layout '" + std::string(name) +
                              "' (known: " + jointLayoutNames() + ")");
}

const std::vector<const JointLayout*>& allJointLayouts() {
  static const std::vector<const JointLayout*> all = [] {
    std::vector<const JointLayout*> v;
    for (const auto& l : layouts()) v.push_back(&l);
    return v;
  }();
  return all;
}

std::string jointLayoutNames() {
  std::string s;
  for (const auto& l : layouts()) s += (s.empty() ? "" : ", ") + l.name;
  return s;
}

}  // namespace at
