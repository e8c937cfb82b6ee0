#include "motion/bvh.h"

#include <cmath>
#include <cstdio>
#include <functional>

#include <Eigen/SVD>

#include "common/error.h"

namespace at {

namespace {
constexpr int kMaxJoints = 10000;
constexpr long kMaxFrames = 100000000;
constexpr double kMaxAbsValue = 1e7;
constexpr std::size_t kMaxHeaderBytes = 16 << 20;

struct Token {
  std::string_view text;
  int line;
};

bool parseChannel(std::string_view s, BvhChannel& c) {
  static const std::pair<std::string_view, BvhChannel> names[] = {
      {"Xposition", BvhChannel::Xposition}, {"Yposition", BvhChannel::Yposition},
      {"Zposition", BvhChannel::Zposition}, {"Xrotation", BvhChannel::Xrotation},
      {"Yrotation", BvhChannel::Yrotation}, {"Zrotation", BvhChannel::Zrotation}};
  for (const auto& [n, v] : names) {
    if (s.size() == n.size()) {
      bool eq = true;
      for (std::size_t i = 0; i < s.size(); ++i)
        if (std::tolower(static_cast<unsigned char>(s[i])) != std::tolower(static_cast<unsigned char>(n[i]))) eq = false;
      if (eq) {
        c = v;
        return true;
      }
    }
  }
  return false;
}

Eigen::Matrix3d axisRotation(BvhChannel c, double degrees) {
  const double a = degrees * M_PI / 180.0;
  switch (c) {
    case BvhChannel::Xrotation: return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
    case BvhChannel::Yrotation: return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    case BvhChannel::Zrotation: return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    default: return Eigen::Matrix3d::Identity();
  }
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// Hierarchy

std::vector<Eigen::Vector3d> BvhHierarchy::forwardKinematics(const std::vector<double>& channels) const {
  std::vector<Eigen::Vector3d> pos(joints.size());
  std::vector<Eigen::Matrix3d> rot(joints.size());
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const BvhJoint& joint = joints[j];
    Eigen::Vector3d t = joint.offset;
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    const bool add = additivePositions && joint.parent >= 0;
    for (std::size_t k = 0; k < joint.channels.size(); ++k) {
      const double v = channels[joint.firstChannel + k];
      switch (joint.channels[k]) {
        case BvhChannel::Xposition: t.x() = add ? t.x() + v : v; break;
        case BvhChannel::Yposition: t.y() = add ? t.y() + v : v; break;
        case BvhChannel::Zposition: t.z() = add ? t.z() + v : v; break;
        default: r = r * axisRotation(joint.channels[k], v); break;
      }
    }
    if (joint.parent < 0) {
      pos[j] = t;
      rot[j] = r;
    } else {
      pos[j] = pos[joint.parent] + rot[joint.parent] * t;
      rot[j] = rot[joint.parent] * r;
    }
  }
  return pos;
}

std::vector<Eigen::Vector3d> BvhHierarchy::restPositions() const {
  std::vector<Eigen::Vector3d> pos(joints.size());
  for (std::size_t j = 0; j < joints.size(); ++j)
    pos[j] = (joints[j].parent < 0 ? Eigen::Vector3d::Zero() : pos[joints[j].parent]) + joints[j].offset;
  return pos;
}

int BvhHierarchy::indexOf(std::string_view name) const {
  for (std::size_t j = 0; j < joints.size(); ++j)
    if (joints[j].name == name) return static_cast<int>(j);
  return -1;
}

// ---------------------------------------------------------------------------------------------
// Parser

BvhStreamParser::BvhStreamParser(std::string sourceName) : source_(std::move(sourceName)) {}

void BvhStreamParser::feed(std::string_view bytes) {
  if (finished_) return;
  lines_.feed(bytes);
  pump();
}

void BvhStreamParser::finish() {
  if (finished_) return;
  lines_.finish();
  pump();
  finished_ = true;
  if (!headerReady_) {
    if (headerText_.find_first_not_of(" \t\r\n") == std::string::npos)
      throw InputError(source_, 0, "empty file: no BVH hierarchy");
    // A syntax error inside what there is says more than "truncated".
    headerEndReached_ = false;
    try {
      parseHeader();
    } catch (const InputError&) {
      if (!headerEndReached_) throw;
    }
    throw InputError(source_, lastLine_, "truncated BVH: the file ends before the MOTION section's "
                                         "'Frame Time:' line");
  }
  if (framesRead_ < hierarchy_.declaredFrames)
    throw InputError(source_, lastLine_,
                     "truncated BVH: the header says " + std::to_string(hierarchy_.declaredFrames) +
                         " frames, the file has " + std::to_string(framesRead_));
}

void BvhStreamParser::pump() {
  if (lines_.overlong())
    throw InputError(source_, lastLine_ + 1, "line longer than 16 MiB: not a BVH text file");
  std::string line;
  int number = 0;
  while (lines_.next(line, number)) {
    lastLine_ = number;
    if (!headerReady_) {
      if (line.find('\0') != std::string::npos)
        throw InputError(source_, number, "binary data (NUL byte): not a BVH text file");
      headerText_ += line;
      headerText_ += '\n';
      headerLineNumbers_.push_back(number);
      if (headerText_.size() > kMaxHeaderBytes)
        throw InputError(source_, number, "BVH header larger than 16 MiB");
      // The header ends with the "Frame Time:" line.
      std::string_view v(line);
      const auto first = v.find_first_not_of(" \t");
      if (first != std::string_view::npos && v.substr(first).rfind("Frame", 0) == 0 &&
          v.find("Time") != std::string_view::npos) {
        parseHeader();
        headerReady_ = true;
      }
    } else {
      parseMotionLine(line, number);
    }
  }
}

void BvhStreamParser::parseHeader() {
  // Tokenise the header with line numbers.
  std::vector<Token> tokens;
  {
    std::string_view all(headerText_);
    std::size_t pos = 0;
    for (int lineNumber : headerLineNumbers_) {
      const std::size_t nl = all.find('\n', pos);
      for (auto t : splitWhitespace(all.substr(pos, nl - pos))) tokens.push_back({t, lineNumber});
      pos = nl + 1;
    }
  }
  std::size_t i = 0;
  auto fail = [&](const std::string& what) -> InputError {
    if (i >= tokens.size()) headerEndReached_ = true;
    const int line = i < tokens.size() ? tokens[i].line : lastLine_;
    return InputError(source_, line, what);
  };
  auto expect = [&](std::string_view word) {
    if (i >= tokens.size() || tokens[i].text != word)
      throw fail("expected '" + std::string(word) + "'" +
                 (i < tokens.size() ? ", found '" + std::string(tokens[i].text) + "'" : ", found end of header"));
    ++i;
  };
  auto number = [&](const char* what) {
    double v;
    if (i >= tokens.size() || !parseFiniteDouble(tokens[i].text, v))
      throw fail(std::string("expected a finite number for ") + what +
                 (i < tokens.size() ? ", found '" + std::string(tokens[i].text) + "'" : ""));
    if (std::abs(v) > kMaxAbsValue) throw fail(std::string("absurd value for ") + what);
    ++i;
    return v;
  };

  expect("HIERARCHY");
  if (i >= tokens.size() || tokens[i].text != "ROOT") throw fail("expected 'ROOT'");

  BvhHierarchy& h = hierarchy_;
  // Explicit stack instead of recursion: a hostile file cannot overflow the call stack.
  std::vector<int> stack;
  bool rootSeen = false;
  while (true) {
    if (i >= tokens.size()) throw fail("unexpected end of header inside the hierarchy");
    const std::string_view word = tokens[i].text;
    if (word == "ROOT" || word == "JOINT") {
      if (word == "ROOT" && (rootSeen || !stack.empty())) throw fail("only one ROOT hierarchy is supported");
      if (word == "JOINT" && stack.empty()) throw fail("JOINT outside the ROOT's braces");
      if (!stack.empty() && h.joints[stack.back()].endSite) throw fail("an End Site cannot have children");
      rootSeen = true;
      const int line = tokens[i].line;
      ++i;
      std::string name;
      while (i < tokens.size() && tokens[i].line == line && tokens[i].text != "{") {
        if (!name.empty()) name += ' ';
        name += tokens[i].text;
        ++i;
      }
      if (name.empty()) throw fail("joint without a name");
      if (static_cast<int>(h.joints.size()) >= kMaxJoints) throw fail("more than 10000 joints");
      BvhJoint j;
      j.name = name;
      j.parent = stack.empty() ? -1 : stack.back();
      j.line = line;
      expect("{");
      expect("OFFSET");
      j.offset.x() = number("OFFSET x");
      j.offset.y() = number("OFFSET y");
      j.offset.z() = number("OFFSET z");
      if (i < tokens.size() && tokens[i].text == "CHANNELS") {
        ++i;
        const double n = number("the channel count");
        if (n < 0 || n > 6 || n != std::floor(n)) throw fail("channel count must be 0..6");
        j.firstChannel = h.channelCount;
        for (int k = 0; k < static_cast<int>(n); ++k) {
          BvhChannel c;
          if (i >= tokens.size() || !parseChannel(tokens[i].text, c))
            throw fail("unknown channel '" + (i < tokens.size() ? std::string(tokens[i].text) : std::string()) +
                       "' (expected X/Y/Z position or rotation)");
          for (BvhChannel other : j.channels)
            if (other == c) throw fail("channel '" + std::string(tokens[i].text) + "' given twice");
          j.channels.push_back(c);
          ++i;
        }
        h.channelCount += static_cast<int>(n);
      }
      stack.push_back(static_cast<int>(h.joints.size()));
      h.joints.push_back(std::move(j));
    } else if (word == "End") {
      if (stack.empty()) throw fail("End Site outside a joint");
      if (h.joints[stack.back()].endSite) throw fail("an End Site cannot have children");
      const int line = tokens[i].line;
      ++i;
      expect("Site");
      BvhJoint j;
      j.name = h.joints[stack.back()].name + "_end";
      j.parent = stack.back();
      j.endSite = true;
      j.line = line;
      j.firstChannel = h.channelCount;
      expect("{");
      expect("OFFSET");
      j.offset.x() = number("OFFSET x");
      j.offset.y() = number("OFFSET y");
      j.offset.z() = number("OFFSET z");
      if (static_cast<int>(h.joints.size()) >= kMaxJoints) throw fail("more than 10000 joints");
      stack.push_back(static_cast<int>(h.joints.size()));
      h.joints.push_back(std::move(j));
    } else if (word == "}") {
      if (stack.empty()) throw fail("unbalanced '}'");
      stack.pop_back();
      ++i;
      if (stack.empty()) break;
    } else if (word == "MOTION") {
      throw fail("MOTION before the hierarchy's braces are closed (" + std::to_string(stack.size()) +
                 " still open)");
    } else {
      throw fail("unexpected '" + std::string(word) + "' in the hierarchy");
    }
  }
  if (h.joints.empty()) throw fail("no joints");
  expect("MOTION");
  // "Frames: N" (also "Frames:N")
  int framesLine = i < tokens.size() ? tokens[i].line : lastLine_;
  if (i < tokens.size() && tokens[i].text.rfind("Frames:", 0) == 0 && tokens[i].text.size() > 7) {
    double n;
    if (!parseFiniteDouble(tokens[i].text.substr(7), n)) throw fail("bad frame count");
    h.declaredFrames = static_cast<long>(n);
    ++i;
  } else {
    expect("Frames:");
    framesLine = i < tokens.size() ? tokens[i].line : lastLine_;
    const double n = number("the frame count");
    if (n != std::floor(n) || n < 0) throw fail("the frame count must be a whole number");
    if (n > kMaxFrames) throw fail("absurd frame count");
    h.declaredFrames = static_cast<long>(n);
  }
  if (h.declaredFrames <= 0) throw InputError(source_, framesLine, "the file has no frames (Frames: 0)");
  expect("Frame");
  if (i < tokens.size() && tokens[i].text.rfind("Time:", 0) == 0 && tokens[i].text.size() > 5) {
    if (!parseFiniteDouble(tokens[i].text.substr(5), h.frameTime)) throw fail("bad frame time");
    ++i;
  } else {
    expect("Time:");
    h.frameTime = number("the frame time");
  }
  if (!(h.frameTime > 0.0) || h.frameTime > 60.0)
    throw fail("frame time must be between 0 and 60 seconds");
  if (i != tokens.size()) throw fail("unexpected '" + std::string(tokens[i].text) + "' after the frame time");
  headerText_.clear();
  headerText_.shrink_to_fit();
  headerLineNumbers_.clear();
}

void BvhStreamParser::parseMotionLine(const std::string& line, int lineNumber) {
  const auto fields = splitWhitespace(line);
  if (fields.empty()) return;  // blank lines between or after frames
  if (framesRead_ >= hierarchy_.declaredFrames)
    throw InputError(source_, lineNumber,
                     "more motion lines than the header's Frames: " + std::to_string(hierarchy_.declaredFrames));
  if (static_cast<int>(fields.size()) != hierarchy_.channelCount)
    throw InputError(source_, lineNumber,
                     "frame " + std::to_string(framesRead_) + " has " + std::to_string(fields.size()) +
                         " values, the hierarchy declares " + std::to_string(hierarchy_.channelCount) + " channels");
  std::vector<double> values(fields.size());
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (!parseFiniteDouble(fields[k], values[k]))
      throw InputError(source_, lineNumber,
                       "value " + std::to_string(k + 1) + " of frame " + std::to_string(framesRead_) + " ('" +
                           std::string(fields[k]) + "') is not a finite number");
    if (std::abs(values[k]) > kMaxAbsValue)
      throw InputError(source_, lineNumber, "absurd value " + std::string(fields[k]) + " in frame " +
                                                std::to_string(framesRead_));
  }
  if (framesRead_ == 0) {
    // Position channels of non-root joints near zero while their offsets are not: displacements.
    double toOffset = 0, toZero = 0;
    for (const BvhJoint& j : hierarchy_.joints) {
      if (j.parent < 0) continue;
      for (std::size_t k = 0; k < j.channels.size(); ++k) {
        const int axis = j.channels[k] == BvhChannel::Xposition ? 0 : j.channels[k] == BvhChannel::Yposition ? 1
                       : j.channels[k] == BvhChannel::Zposition ? 2 : -1;
        if (axis < 0) continue;
        toOffset += std::abs(values[j.firstChannel + k] - j.offset[axis]);
        toZero += std::abs(values[j.firstChannel + k]);
      }
    }
    hierarchy_.additivePositions = toZero < toOffset;
  }
  ready_.push_back(std::move(values));
  ++framesRead_;
}

bool BvhStreamParser::nextFrame(std::vector<double>& channels) {
  if (ready_.empty()) return false;
  channels = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

// ---------------------------------------------------------------------------------------------
// Writer

BvhWriter::BvhWriter(const Skeleton& first) : first_(first) {
  const JointLayout& layout = *first.layout;
  children_ = layout.children();
  std::function<void(int, int, Eigen::Vector3d)> add = [&](int joint, int parentNode, Eigen::Vector3d offset) {
    Node n;
    n.name = layout.joints[joint];
    n.parentNode = parentNode;
    n.layoutJoint = joint;
    n.restOffset = offset;
    const auto& kids = children_[joint];
    n.leaf = kids.empty();
    if (kids.size() == 1) n.bone = kids[0];
    const int self = static_cast<int>(nodes_.size());
    nodes_.push_back(n);
    if (kids.size() == 1) {
      add(kids[0], self, first.position[kids[0]] - first.position[joint]);
      return;
    }
    for (int c : kids) {
      Node h;
      h.name = layout.joints[joint] + "_to_" + layout.joints[c];
      h.parentNode = self;
      h.layoutJoint = joint;
      h.bone = c;
      const int hi = static_cast<int>(nodes_.size());
      nodes_.push_back(h);
      add(c, hi, first.position[c] - first.position[joint]);
    }
  };
  add(layout.root(), -1, Eigen::Vector3d::Zero());
}

namespace {
std::string bvhName(std::string s) {
  for (char& c : s)
    if (c == ' ' || c == '/' || c == '{' || c == '}') c = '_';
  return s;
}

Eigen::Matrix3d bestRotation(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < from.size(); ++k) cov += to[k] * from[k].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Eigen::Matrix3d aim(const Eigen::Matrix3d& frame, const Eigen::Vector3d& rest, const Eigen::Vector3d& now) {
  const Eigen::Vector3d a = frame * rest;
  if (a.norm() < 1e-12 || now.norm() < 1e-12) return frame;
  return Eigen::Quaterniond::FromTwoVectors(a, now).toRotationMatrix() * frame;
}
}  // namespace

std::string BvhWriter::header(double frameTime, long frames) const {
  const auto& nodes = nodes_;
  std::string out = "HIERARCHY\n";
  char buf[256];
  // Emit in order; close braces when the next node is not a descendant.
  std::vector<int> open;
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    while (!open.empty() && open.back() != nodes[n].parentNode) {
      out += std::string(open.size() - 1, '\t') + "}\n";
      open.pop_back();
    }
    const std::string ind(open.size(), '\t');
    out += ind + (nodes[n].parentNode < 0 ? "ROOT " : "JOINT ") + bvhName(nodes[n].name) + "\n" + ind + "{\n";
    std::snprintf(buf, sizeof buf, "%s\tOFFSET %.6f %.6f %.6f\n", ind.c_str(), nodes[n].restOffset.x(),
                  nodes[n].restOffset.y(), nodes[n].restOffset.z());
    out += buf;
    out += ind + (nodes[n].parentNode < 0 ? "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                                          : "\tCHANNELS 3 Zrotation Yrotation Xrotation\n");
    if (nodes[n].leaf) out += ind + "\tEnd Site\n" + ind + "\t{\n" + ind + "\t\tOFFSET 0.000000 0.000000 0.000000\n" + ind + "\t}\n";
    open.push_back(static_cast<int>(n));
  }
  while (!open.empty()) {
    out += std::string(open.size() - 1, '\t') + "}\n";
    open.pop_back();
  }
  std::snprintf(buf, sizeof buf, "MOTION\nFrames: %ld\nFrame Time: %.8f\n", frames, frameTime);
  out += buf;
  return out;
}

std::string BvhWriter::motionLine(const Skeleton& frame) const {
  const auto& nodes = nodes_;
  const Skeleton& first = first_;
  const auto& children = children_;
  std::vector<Eigen::Matrix3d> global(nodes.size());
  std::string out;
  char buf[128];
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    const Node& node = nodes[n];
    const Eigen::Matrix3d parent = node.parentNode < 0 ? Eigen::Matrix3d::Identity() : global[node.parentNode];
    const int j = node.layoutJoint;
    if (node.bone >= 0) {
      // This node's frame carries one bone: aim it with the smallest rotation (no added twist).
      const Eigen::Vector3d rest = first.position[node.bone] - first.position[j];
      global[n] = aim(parent, rest, frame.position[node.bone] - frame.position[j]);
    } else if (!node.leaf) {
      // Several bones: the best-fitting rotation of all of them; helpers aim each exactly.
      std::vector<Eigen::Vector3d> from, to;
      for (int c : children[j]) {
        from.push_back(first.position[c] - first.position[j]);
        to.push_back(frame.position[c] - frame.position[j]);
      }
      global[n] = bestRotation(from, to);
    } else {
      global[n] = parent;
    }
    const Eigen::Matrix3d local = parent.transpose() * global[n];
    const Eigen::Vector3d e = local.eulerAngles(2, 1, 0) * (180.0 / M_PI);
    if (node.parentNode < 0) {
      const Eigen::Vector3d& p = frame.position[j];
      std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f ", p.x(), p.y(), p.z());
      out += buf;
    }
    std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f ", e[0], e[1], e[2]);
    out += buf;
  }
  if (!out.empty()) out.pop_back();
  return out;
}

}  // namespace at
