#include "motion/motion_stream.h"

#include <cmath>
#include <algorithm>
#include <deque>
#include <fstream>
#include <limits>

#include <Eigen/Geometry>
#include <sstream>

#include "common/error.h"
#include "motion/bvh.h"
#include "motion/bvh_mapping.h"
#include "motion/json_skeleton.h"
#include "motion/text_lines.h"

namespace at {

MotionFormat detectMotionFormat(std::string_view head) {
  const auto first = head.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
  if (first == std::string_view::npos) return MotionFormat::Unknown;
  head.remove_prefix(first);
  if (head.rfind("HIERARCHY", 0) == 0) return MotionFormat::Bvh;
  if (head.rfind("PathFileType", 0) == 0) return MotionFormat::Trc;
  if (head[0] == '{') return MotionFormat::Json;
  return MotionFormat::Unknown;
}

std::string_view motionFormatName(MotionFormat f) {
  switch (f) {
    case MotionFormat::Bvh: return "bvh";
    case MotionFormat::Trc: return "trc";
    case MotionFormat::Json: return "json";
    default: return "unknown";
  }
}

namespace {
struct NamedUnit {
  std::string_view name;
  double metres;
};
constexpr NamedUnit kUnits[] = {{"m", 1.0},        {"dm", 0.1},       {"cm", 0.01},
                                {"mm", 0.001},     {"inch", 0.0254},  {"ft", 0.3048},
                                {"cmu", 0.056444}};  // CMU: (1/0.45) inch
constexpr double kTypicalStature = 1.7;

const JointLayout& outputLayout(const MotionReadOptions& o) { return o.layout ? *o.layout : jointLayout("smpl-24"); }

double maxDisplacement(const Skeleton& a, const Skeleton& b) {
  double d = 0;
  for (int j = 0; j < a.size(); ++j)
    if (a.valid(j) && b.valid(j)) d = std::max(d, (a.position[j] - b.position[j]).norm());
  return d;
}

// Frame times are written rounded (".0083333"): a rate within 0.05 % of a whole number (or of
// an NTSC rate) is that rate.
double snapFrameRate(double fps) {
  for (double candidate : {std::round(fps), std::round(fps * 1.001) / 1.001})
    if (candidate > 0 && std::abs(fps - candidate) < 5e-4 * candidate) return candidate;
  return fps;
}

// Holds back the first frames to find a rest pose at the start: the CMU T-pose frame, and the few
// frames DAZ conversions take to blend out of it. Those jump far more per frame than the motion
// that follows; leading frames whose jump to the next frame exceeds five times the median jump
// of the first second (and a tenth of the stature) are dropped, at most kMaxDropped of them.
class RestFrameFilter {
 public:
  static constexpr std::size_t kWindow = 48;
  static constexpr std::size_t kMaxDropped = 8;

  RestFrameFilter(RestFrame mode, double stature) : mode_(mode), stature_(stature) {}
  void push(Skeleton s) { q_.push_back(std::move(s)); }
  bool pop(Skeleton& out, bool finished) {
    if (!decided_) {
      if (q_.size() < kWindow && !finished) return false;
      decided_ = true;
      decide();
    }
    if (q_.empty()) return false;
    out = std::move(q_.front());
    q_.pop_front();
    return true;
  }
  std::size_t dropped() const { return dropped_; }

 private:
  void decide() {
    if (mode_ == RestFrame::Keep || q_.size() < 2) return;
    if (mode_ == RestFrame::Drop) {
      q_.pop_front();
      dropped_ = 1;
      return;
    }
    if (q_.size() < 8) return;  // too short to tell a rest pose from motion
    std::vector<double> jumps;
    for (std::size_t k = 0; k + 1 < q_.size(); ++k) jumps.push_back(maxDisplacement(q_[k], q_[k + 1]));
    std::vector<double> sorted = jumps;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double limit = std::max(5.0 * sorted[sorted.size() / 2], 0.1 * stature_ / 4);
    std::size_t n = 0;
    while (n < kMaxDropped && n < jumps.size() && jumps[n] > limit) ++n;
    // The first frame must be the outlier; a fast start that is still fast later is motion.
    if (n == 0 || jumps[0] <= 0.1 * stature_) return;
    for (std::size_t k = 0; k < n; ++k) q_.pop_front();
    dropped_ = n;
  }

  RestFrame mode_;
  double stature_;
  std::deque<Skeleton> q_;
  bool decided_ = false;
  std::size_t dropped_ = 0;
};

// ---------------------------------------------------------------------------------------------
class BvhMotionStream : public MotionStream {
 public:
  BvhMotionStream(const MotionReadOptions& o, std::string source)
      : options_(o), layout_(outputLayout(o)), parser_(source), source_(std::move(source)), rest_(o.restFrame, 1.7) {}

  void feed(std::string_view bytes) override {
    parser_.feed(bytes);
    drain();
  }
  void finish() override {
    parser_.finish();
    finished_ = true;
    drain();
  }
  bool headerReady() const override { return parser_.headerReady(); }
  double fps() const override { return snapFrameRate(1.0 / parser_.hierarchy().frameTime); }
  long expectedFrames() const override {
    return parser_.headerReady() ? parser_.hierarchy().declaredFrames - static_cast<long>(rest_.dropped()) : 0;
  }
  bool next(Skeleton& out) override { return rest_.pop(out, finished_); }
  std::string describe() const override {
    std::ostringstream s;
    s << "BVH " << parser_.hierarchy().joints.size() << " joints, " << parser_.hierarchy().declaredFrames
      << " frames at " << fps() << " fps; rest stature " << restStatureUnits_ << " units, " << metresPerUnit_
      << " m per unit, " << upName_ << " up" << (rest_.dropped() ? "; dropped " + std::to_string(rest_.dropped()) + " rest frame(s) at the start" : "") << "; mapping: "
      << mapping_.describe(parser_.hierarchy());
    return s.str();
  }

 private:
  void setup() {
    const BvhHierarchy& h = parser_.hierarchy();
    mapping_ = BvhLandmarkMapping::build(h, source_);
    auto rest = h.restPositions();
    // Up: from the ankles towards the neck in the rest pose (most files are Y up; MakeHuman's
    // are Z up). The rotation brings that axis to +Y.
    Eigen::Vector3d up = Eigen::Vector3d::UnitY();
    if (options_.up == UpAxis::Z) {
      up = Eigen::Vector3d::UnitZ();
    } else if (options_.up == UpAxis::Auto) {
      LandmarkSet l = mapping_.landmarks(rest, 1.0);
      deriveMissingLandmarks(l);
      if (l.has(Landmark::Neck) && l.has(Landmark::LAnkle) && l.has(Landmark::RAnkle)) {
        const Eigen::Vector3d v = l.at(Landmark::Neck) - 0.5 * (l.at(Landmark::LAnkle) + l.at(Landmark::RAnkle));
        int axis;
        v.cwiseAbs().maxCoeff(&axis);
        up = Eigen::Vector3d::Unit(axis) * (v[axis] < 0 ? -1.0 : 1.0);
      }
    }
    upRotation_ = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitY()).toRotationMatrix();
    double lo = std::numeric_limits<double>::max(), hi = -lo;
    for (const auto& p : rest) {
      const double y = (upRotation_ * p).y();
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
    upName_ = up.x() != 0 ? (up.x() > 0 ? "+X" : "-X") : up.y() != 0 ? (up.y() > 0 ? "+Y" : "-Y") : (up.z() > 0 ? "+Z" : "-Z");
    restStatureUnits_ = hi - lo;
    if (!(restStatureUnits_ > 0))
      throw InputError(source_, 0, "the rest skeleton has no height (all joints at one level)");
    if (options_.stature > 0) {
      metresPerUnit_ = options_.stature / restStatureUnits_;
    } else if (options_.metresPerUnit > 0) {
      metresPerUnit_ = options_.metresPerUnit;
    } else {
      double best = 1e9;
      for (const auto& u : kUnits) {
        const double miss = std::abs(std::log(restStatureUnits_ * u.metres / kTypicalStature));
        if (miss < best) {
          best = miss;
          metresPerUnit_ = u.metres;
        }
      }
    }
    rest_ = RestFrameFilter(options_.restFrame, restStatureUnits_ * metresPerUnit_);
    ready_ = true;
  }

  void drain() {
    if (!parser_.headerReady()) return;
    if (!ready_) setup();
    std::vector<double> channels;
    while (parser_.nextFrame(channels)) {
      auto pos = parser_.hierarchy().forwardKinematics(channels);
      for (auto& p : pos) p = upRotation_ * p;
      if (mapping_.exactLayout() == &layout_) {
        rest_.push(mapping_.exactSkeleton(pos, metresPerUnit_));
      } else {
        rest_.push(skeletonFromLandmarks(mapping_.landmarks(pos, metresPerUnit_), layout_));
      }
    }
  }

  MotionReadOptions options_;
  const JointLayout& layout_;
  BvhStreamParser parser_;
  std::string source_;
  BvhLandmarkMapping mapping_;
  bool ready_ = false;
  bool finished_ = false;
  double metresPerUnit_ = 1.0;
  double restStatureUnits_ = 0.0;
  Eigen::Matrix3d upRotation_ = Eigen::Matrix3d::Identity();
  std::string upName_ = "+Y";
  RestFrameFilter rest_;
};

// ---------------------------------------------------------------------------------------------
// TRC (OpenSim / Pose2Sim markers): 5 header lines, then "Frame# Time x y z x y z ..." rows.
class TrcMotionStream : public MotionStream {
 public:
  TrcMotionStream(const MotionReadOptions& o, std::string source)
      : options_(o), layout_(outputLayout(o)), source_(std::move(source)) {}

  void feed(std::string_view bytes) override {
    lines_.feed(bytes);
    pump();
  }
  void finish() override {
    lines_.finish();
    finished_ = true;
    pump();
    if (!headerReady_) throw InputError(source_, lastLine_, "truncated TRC: the header (5 lines) is incomplete");
    if (frames_ == 0) throw InputError(source_, lastLine_, "the file has no frames");
    if (declaredFrames_ > 0 && frames_ < declaredFrames_)
      throw InputError(source_, lastLine_, "truncated TRC: the header says " + std::to_string(declaredFrames_) +
                                               " frames, the file has " + std::to_string(frames_));
  }
  bool headerReady() const override { return headerReady_; }
  double fps() const override { return rate_; }
  long expectedFrames() const override { return declaredFrames_; }
  bool next(Skeleton& out) override {
    if (q_.empty()) return false;
    out = std::move(q_.front());
    q_.pop_front();
    return true;
  }
  std::string describe() const override {
    std::ostringstream s;
    s << "TRC " << markers_.size() << " markers at " << rate_ << " fps, " << metresPerUnit_ << " m per unit, "
      << (zUp_ ? "Z" : "Y") << " up; " << mapped_ << " markers mapped" << (unknown_.empty() ? "" : ", ignored:" + unknown_);
    return s.str();
  }

 private:
  static std::vector<std::string_view> fields(std::string_view line) {
    if (line.find('\t') == std::string_view::npos) return splitWhitespace(line);
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (true) {
      const std::size_t t = line.find('\t', i);
      std::string_view f = line.substr(i, t == std::string_view::npos ? std::string_view::npos : t - i);
      while (!f.empty() && (f.back() == ' ' || f.back() == '\r')) f.remove_suffix(1);
      while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
      out.push_back(f);
      if (t == std::string_view::npos) break;
      i = t + 1;
    }
    while (!out.empty() && out.back().empty()) out.pop_back();
    return out;
  }

  static Landmark* markerLandmark(std::string name, Landmark& storage) {
    for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    // Pose2Sim's names first: its "Head" is the top of the head, "Hip" the pelvis.
    static const std::pair<std::string_view, Landmark> own[] = {
        {"hip", Landmark::Pelvis}, {"midhip", Landmark::Pelvis}, {"head", Landmark::HeadTop}};
    for (const auto& [n, l] : own)
      if (name == n) {
        storage = l;
        return &storage;
      }
    for (const JointLayout* layout : allJointLayouts())
      for (int j = 0; j < layout->size(); ++j) {
        std::string jn = layout->joints[j];
        for (auto& c : jn) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (jn == name) {
          storage = layout->landmarks[j];
          return &storage;
        }
      }
    return nullptr;
  }

  void pump() {
    if (lines_.overlong()) throw InputError(source_, lastLine_ + 1, "line longer than 16 MiB: not a TRC text file");
    std::string line;
    int n;
    while (lines_.next(line, n)) {
      lastLine_ = n;
      if (line.find('\0') != std::string::npos) throw InputError(source_, n, "binary data (NUL byte): not a TRC file");
      if (!headerReady_) header(line, n);
      else row(line, n);
    }
  }

  void header(const std::string& line, int n) {
    const auto f = fields(line);
    ++headerLine_;
    if (headerLine_ == 1) {
      if (line.rfind("PathFileType", 0) != 0) throw InputError(source_, n, "expected 'PathFileType' (not a TRC file)");
    } else if (headerLine_ == 2) {
      for (auto x : f) keys_.emplace_back(x);
    } else if (headerLine_ == 3) {
      for (std::size_t k = 0; k < keys_.size() && k < f.size(); ++k) {
        const std::string v(f[k]);
        double d;
        if (keys_[k] == "DataRate" || (keys_[k] == "CameraRate" && rate_ <= 0)) {
          if (!parseFiniteDouble(v, d) || d <= 0 || d > 100000) throw InputError(source_, n, keys_[k] + " must be a positive number");
          rate_ = d;
        } else if (keys_[k] == "NumFrames") {
          if (!parseFiniteDouble(v, d) || d < 0 || d > 1e8) throw InputError(source_, n, "bad NumFrames '" + v + "'");
          declaredFrames_ = static_cast<long>(d);
        } else if (keys_[k] == "NumMarkers") {
          if (!parseFiniteDouble(v, d) || d < 1 || d > 10000) throw InputError(source_, n, "bad NumMarkers '" + v + "'");
          declaredMarkers_ = static_cast<int>(d);
        } else if (keys_[k] == "Units") {
          if (options_.metresPerUnit > 0) continue;
          static const std::pair<std::string_view, double> units[] = {{"m", 1}, {"mm", 0.001}, {"cm", 0.01}, {"dm", 0.1}, {"in", 0.0254}};
          bool ok = false;
          for (const auto& [u, m] : units)
            if (v == u) {
              metresPerUnit_ = m;
              ok = true;
            }
          if (!ok) throw InputError(source_, n, "unknown Units '" + v + "' (expected m, mm, cm)");
        }
      }
      if (rate_ <= 0) throw InputError(source_, n, "missing DataRate");
      if (options_.metresPerUnit > 0) metresPerUnit_ = options_.metresPerUnit;
    } else if (headerLine_ == 4) {
      if (f.size() < 3 || f[0] != "Frame#") throw InputError(source_, n, "expected 'Frame#  Time  marker names...'");
      for (std::size_t k = 2; k < f.size(); ++k)
        if (!f[k].empty()) markers_.emplace_back(f[k]);
      if (declaredMarkers_ > 0 && static_cast<int>(markers_.size()) != declaredMarkers_)
        throw InputError(source_, n, "the header says " + std::to_string(declaredMarkers_) + " markers, this line names " +
                                         std::to_string(markers_.size()));
      for (const auto& m : markers_) {
        Landmark storage;
        Landmark* l = markerLandmark(m, storage);
        markerLandmarks_.push_back(l ? static_cast<int>(*l) : -1);
        if (l) ++mapped_;
        else unknown_ += " " + m;
      }
      if (mapped_ == 0) throw InputError(source_, n, "none of the marker names is a known joint");
    } else if (headerLine_ == 5) {
      headerReady_ = true;  // X1 Y1 Z1 ...
    }
  }

  void row(const std::string& line, int n) {
    const auto f = fields(line);
    if (f.empty()) return;  // Pose2Sim's augmented files have a blank line here
    if (static_cast<long>(frames_) >= declaredFrames_ && declaredFrames_ > 0)
      throw InputError(source_, n, "more rows than the header's NumFrames " + std::to_string(declaredFrames_));
    const std::size_t want = 2 + 3 * markers_.size();
    if (f.size() > want || f.size() < 2)
      throw InputError(source_, n, "row has " + std::to_string(f.size()) + " fields, expected " + std::to_string(want));
    LandmarkSet set;
    for (std::size_t m = 0; m < markers_.size(); ++m) {
      Eigen::Vector3d p;
      bool present = true;
      for (int c = 0; c < 3; ++c) {
        const std::size_t k = 2 + 3 * m + c;
        if (k >= f.size() || f[k].empty() || f[k] == "NaN" || f[k] == "nan") {
          present = false;  // a missing marker in this frame
          continue;
        }
        if (!parseFiniteDouble(f[k], p[c]) || std::abs(p[c]) > 1e7)
          throw InputError(source_, n, "marker " + markers_[m] + " of frame " + std::to_string(frames_) + ": '" +
                                           std::string(f[k]) + "' is not a finite number");
      }
      if (!present || markerLandmarks_[m] < 0) continue;
      p *= metresPerUnit_;
      const auto l = static_cast<Landmark>(markerLandmarks_[m]);
      if (!set.has(l)) set.set(l, p, 1.0);
    }
    if (!upDecided_) decideUp(set);
    if (zUp_)
      for (int l = 0; l < kLandmarkCount; ++l) {
        auto& p = set.position[l];
        p = Eigen::Vector3d(p.x(), p.z(), -p.y());
      }
    q_.push_back(skeletonFromLandmarks(std::move(set), layout_));
    ++frames_;
  }

  // OpenSim files are Y up; others may be Z up. Decide from where the head is relative to the feet.
  void decideUp(const LandmarkSet& s) {
    upDecided_ = true;
    if (options_.up != UpAxis::Auto) {
      zUp_ = options_.up == UpAxis::Z;
      return;
    }
    Eigen::Vector3d top = Eigen::Vector3d::Zero(), bottom = Eigen::Vector3d::Zero();
    int nt = 0, nb = 0;
    for (Landmark l : {Landmark::HeadTop, Landmark::Nose, Landmark::Neck, Landmark::LShoulder, Landmark::RShoulder,
                       Landmark::Pelvis, Landmark::LHip, Landmark::RHip})
      if (s.has(l)) top += s.at(l), ++nt;
    for (Landmark l : {Landmark::LAnkle, Landmark::RAnkle, Landmark::LHeel, Landmark::RHeel, Landmark::LBigToe, Landmark::RBigToe})
      if (s.has(l)) bottom += s.at(l), ++nb;
    if (nt == 0 || nb == 0) return;
    const Eigen::Vector3d up = top / nt - bottom / nb;
    zUp_ = std::abs(up.z()) > std::abs(up.y()) && up.z() > 0;
  }

  MotionReadOptions options_;
  const JointLayout& layout_;
  std::string source_;
  LineSplitter lines_;
  int headerLine_ = 0;
  int lastLine_ = 0;
  bool headerReady_ = false;
  bool finished_ = false;
  std::vector<std::string> keys_;
  std::vector<std::string> markers_;
  std::vector<int> markerLandmarks_;
  int mapped_ = 0;
  std::string unknown_;
  double rate_ = 0;
  long declaredFrames_ = 0;
  int declaredMarkers_ = 0;
  double metresPerUnit_ = 1.0;
  bool upDecided_ = false;
  bool zUp_ = false;
  long frames_ = 0;
  std::deque<Skeleton> q_;
};

// ---------------------------------------------------------------------------------------------
// JSON is one document: it is collected and parsed at the end of input.
class JsonMotionStream : public MotionStream {
 public:
  JsonMotionStream(const MotionReadOptions& o, std::string source) : layout_(outputLayout(o)), source_(std::move(source)) {}
  void feed(std::string_view bytes) override {
    if (text_.size() + bytes.size() > (std::size_t(1) << 31)) throw InputError(source_, 0, "JSON file larger than 2 GiB");
    text_.append(bytes.data(), bytes.size());
  }
  void finish() override {
    seq_ = parseJsonSequence(text_, source_);
    text_.clear();
    ready_ = true;
  }
  bool headerReady() const override { return ready_; }
  double fps() const override { return seq_.fps; }
  long expectedFrames() const override { return static_cast<long>(seq_.frames.size()); }
  SkeletonSpace space() const override { return seq_.space; }
  bool next(Skeleton& out) override {
    if (!ready_ || next_ >= seq_.frames.size()) return false;
    out = convertLayout(seq_.frames[next_++], layout_);
    return true;
  }
  std::string describe() const override {
    return "JSON " + (seq_.layout ? seq_.layout->name : std::string("?")) + ", " + std::to_string(seq_.frames.size()) + " frames";
  }

 private:
  const JointLayout& layout_;
  std::string source_;
  std::string text_;
  SkeletonSequence seq_;
  bool ready_ = false;
  std::size_t next_ = 0;
};
}  // namespace

double parseUnits(std::string_view text) {
  if (text.empty() || text == "auto") return 0.0;
  for (const auto& u : kUnits)
    if (text == u.name) return u.metres;
  double v;
  if (parseFiniteDouble(text, v) && v > 0 && v < 1e6) return v;
  throw std::invalid_argument("unknown units '" + std::string(text) +
                              "' (expected auto, m, dm, cm, mm, inch, ft, cmu or metres per unit)");
}

std::unique_ptr<MotionStream> makeMotionStream(MotionFormat format, const MotionReadOptions& o, std::string source) {
  switch (format) {
    case MotionFormat::Bvh: return std::make_unique<BvhMotionStream>(o, std::move(source));
    case MotionFormat::Trc: return std::make_unique<TrcMotionStream>(o, std::move(source));
    case MotionFormat::Json: return std::make_unique<JsonMotionStream>(o, std::move(source));
    default: throw std::invalid_argument("unknown motion format");
  }
}

SkeletonSequence readMotionFile(const std::string& path, const MotionReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the file");
  std::string head(4096, '\0');
  in.read(head.data(), head.size());
  head.resize(static_cast<std::size_t>(in.gcount()));
  const MotionFormat format = detectMotionFormat(head);
  if (format == MotionFormat::Unknown) throw InputError(path, 1, "not a BVH, TRC or actiontransfer JSON motion file");
  auto stream = makeMotionStream(format, options, path);
  SkeletonSequence seq;
  seq.layout = &outputLayout(options);
  Skeleton s;
  std::string chunk = head;
  while (true) {
    stream->feed(chunk);
    while (stream->next(s)) seq.frames.push_back(std::move(s));
    if (!in) break;
    chunk.assign(1 << 16, '\0');
    in.read(chunk.data(), chunk.size());
    chunk.resize(static_cast<std::size_t>(in.gcount()));
    if (chunk.empty()) break;
  }
  stream->finish();
  while (stream->next(s)) seq.frames.push_back(std::move(s));
  seq.fps = stream->fps();
  seq.space = stream->space();
  seq.description = stream->describe();
  if (seq.frames.empty()) throw InputError(path, 0, "the file has no frames");
  return seq;
}

Skeleton readMotionFrame(const std::string& path, int frame, const MotionReadOptions& options) {
  SkeletonSequence seq = readMotionFile(path, options);
  const int n = static_cast<int>(seq.frames.size());
  const int k = frame < 0 ? n + frame : frame;
  if (k < 0 || k >= n)
    throw InputError(path, 0, "frame " + std::to_string(frame) + " does not exist (the file has " + std::to_string(n) + " frames)");
  return seq.frames[k];
}

}  // namespace at
