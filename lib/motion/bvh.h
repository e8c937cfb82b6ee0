// BVH motion capture: hierarchy, streaming parser, forward kinematics, writer.
#pragma once

#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "motion/text_lines.h"
#include "skeleton/skeleton.h"

namespace at {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;   // End Sites are named "<parent>_end"
  int parent = -1;
  bool endSite = false;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<BvhChannel> channels;
  int firstChannel = 0;  // index of this joint's first value on a motion line
  int line = 0;          // line of the JOINT/ROOT/End Site keyword, for messages
};

struct BvhHierarchy {
  std::vector<BvhJoint> joints;  // parents before children; End Sites included
  int channelCount = 0;
  long declaredFrames = 0;
  double frameTime = 0.0;
  // Position channels on non-root joints: most files give the joint's local position (replacing
  // the offset), some (MakeHuman's) a displacement added to it. Decided from the first frame.
  bool additivePositions = false;

  // World position of every joint (and End Site) for one motion line, in file units.
  std::vector<Eigen::Vector3d> forwardKinematics(const std::vector<double>& channels) const;
  // Positions with all channels zero (offsets only): the skeleton's rest pose.
  std::vector<Eigen::Vector3d> restPositions() const;
  int indexOf(std::string_view name) const;
};

// Parses BVH text fed in chunks. The hierarchy is parsed once its "Frame Time:" line is in;
// after that each complete motion line yields one frame, so memory does not grow with length.
// Errors throw InputError with the source name and line.
class BvhStreamParser {
 public:
  explicit BvhStreamParser(std::string sourceName);
  void feed(std::string_view bytes);
  // End of input: checks that the file was complete.
  void finish();
  bool headerReady() const { return headerReady_; }
  const BvhHierarchy& hierarchy() const { return hierarchy_; }
  // Pops the channels of the next frame; false when none is ready.
  bool nextFrame(std::vector<double>& channels);
  long framesRead() const { return framesRead_; }
  const std::string& sourceName() const { return source_; }

 private:
  void pump();
  void parseHeader();
  void parseMotionLine(const std::string& line, int lineNumber);

  std::string source_;
  LineSplitter lines_;
  std::string headerText_;
  std::vector<int> headerLineNumbers_;
  bool headerReady_ = false;
  bool headerEndReached_ = false;  // the header parse ran out of tokens (a truncated file)
  bool finished_ = false;
  BvhHierarchy hierarchy_;
  std::deque<std::vector<double>> ready_;
  long framesRead_ = 0;
  int lastLine_ = 0;
};

// Writes skeleton frames as BVH. The hierarchy follows the layout's tree with the layout's joint
// names; a joint with several children gets one zero-length helper joint per child so every bone
// keeps its own direction and the file reproduces the joint positions exactly. Offsets are the
// bone lengths of the first frame; rotations are ZYX Euler angles in degrees, metres as units.
class BvhWriter {
 public:
  explicit BvhWriter(const Skeleton& first);
  // HIERARCHY and MOTION header, ending with the "Frame Time:" line.
  std::string header(double frameTime, long frames) const;
  // One motion line (no newline) for a frame of the first frame's layout.
  std::string motionLine(const Skeleton& frame) const;

  struct Node {
    std::string name;
    int parentNode = -1;
    int layoutJoint = -1;  // the layout joint this node sits at
    int bone = -1;         // the child joint this node's frame aims at (single child or helper)
    bool leaf = false;
    Eigen::Vector3d restOffset = Eigen::Vector3d::Zero();
  };

 private:
  Skeleton first_;
  std::vector<std::vector<int>> children_;
  std::vector<Node> nodes_;
};

}  // namespace at
