#include "motion/json_skeleton.h"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "common/error.h"

namespace at {

std::string jsonSequenceHeader(const JointLayout& layout, SkeletonSpace space, double fps) {
  nlohmann::json names = layout.joints;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", fps);
  return std::string("{\"format\": \"actiontransfer.skeleton\", \"version\": 1, \"layout\": \"") + layout.name +
         "\", \"space\": \"" + (space == SkeletonSpace::World ? "world" : "image") + "\", \"fps\": " + buf +
         ",\n \"joints\": " + names.dump() + ",\n \"frames\": [\n";
}

std::string jsonSequenceFrame(const Skeleton& frame, bool first) {
  std::string s = first ? "  [" : ",\n  [";
  char buf[128];
  for (int j = 0; j < frame.size(); ++j) {
    const auto& p = frame.position[j];
    std::snprintf(buf, sizeof buf, "%s[%.6f, %.6f, %.6f, %.4g]", j ? ", " : "", p.x(), p.y(), p.z(), frame.confidence[j]);
    s += buf;
  }
  return s + "]";
}

std::string jsonSequenceFooter() { return "\n ]\n}\n"; }

SkeletonSequence parseJsonSequence(const std::string& text, const std::string& source) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    int line = 1;
    for (std::size_t i = 0; i < std::min<std::size_t>(e.byte, text.size()); ++i) line += text[i] == '\n';
    std::string what = e.what();
    if (auto p = what.find("parse error"); p != std::string::npos) what = what.substr(p);
    throw InputError(source, line, "invalid JSON: " + what);
  }
  auto fail = [&](const std::string& what) { return InputError(source, 0, what); };
  if (!doc.is_object()) throw fail("expected a JSON object with layout, fps, joints and frames");
  if (!doc.contains("layout") || !doc["layout"].is_string()) throw fail("missing \"layout\" (a layout name)");
  const JointLayout* layout = findJointLayout(doc["layout"].get<std::string>());
  if (!layout) throw fail("unknown layout \"" + doc["layout"].get<std::string>() + "\" (known: " + jointLayoutNames() + ")");
  SkeletonSequence seq;
  seq.layout = layout;
  if (doc.contains("space")) {
    if (doc["space"] == "world") seq.space = SkeletonSpace::World;
    else if (doc["space"] == "image") seq.space = SkeletonSpace::Image;
    else throw fail("\"space\" must be \"world\" or \"image\"");
  }
  if (!doc.contains("fps") || !doc["fps"].is_number()) throw fail("missing \"fps\" (frames per second)");
  seq.fps = doc["fps"].get<double>();
  if (!(seq.fps > 0.0) || seq.fps > 10000.0) throw fail("\"fps\" must be between 0 and 10000");
  // Joint order: the file's "joints" list if present (any order of the layout's names).
  std::vector<int> order(layout->size());
  for (int j = 0; j < layout->size(); ++j) order[j] = j;
  if (doc.contains("joints")) {
    const auto& names = doc["joints"];
    if (!names.is_array() || static_cast<int>(names.size()) != layout->size())
      throw fail("\"joints\" must list the " + std::to_string(layout->size()) + " joints of " + layout->name);
    for (int k = 0; k < layout->size(); ++k) {
      if (!names[k].is_string()) throw fail("\"joints\" entry " + std::to_string(k) + " is not a string");
      const int j = layout->indexOf(names[k].get<std::string>());
      if (j < 0) throw fail("unknown joint \"" + names[k].get<std::string>() + "\" for layout " + layout->name);
      order[k] = j;
    }
  }
  if (!doc.contains("frames") || !doc["frames"].is_array()) throw fail("missing \"frames\" array");
  const auto& frames = doc["frames"];
  if (frames.empty()) throw fail("the file has no frames");
  seq.frames.reserve(frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto& fr = frames[f];
    if (!fr.is_array() || static_cast<int>(fr.size()) != layout->size())
      throw fail("frame " + std::to_string(f) + " must have " + std::to_string(layout->size()) + " joints");
    Skeleton s(*layout);
    for (int k = 0; k < layout->size(); ++k) {
      const auto& v = fr[k];
      if (!v.is_array() || (v.size() != 4 && v.size() != 3))
        throw fail("frame " + std::to_string(f) + ", joint " + layout->joints[order[k]] + ": expected [x, y, z, confidence]");
      double x[4] = {0, 0, 0, 1};
      for (std::size_t c = 0; c < v.size(); ++c) {
        if (!v[c].is_number() || !std::isfinite(v[c].get<double>()))
          throw fail("frame " + std::to_string(f) + ", joint " + layout->joints[order[k]] + ": not a finite number");
        x[c] = v[c].get<double>();
      }
      if (std::abs(x[0]) > 1e7 || std::abs(x[1]) > 1e7 || std::abs(x[2]) > 1e7)
        throw fail("frame " + std::to_string(f) + ", joint " + layout->joints[order[k]] + ": absurd coordinate");
      if (x[3] < 0.0 || x[3] > 1.0)
        throw fail("frame " + std::to_string(f) + ", joint " + layout->joints[order[k]] + ": confidence must be in [0, 1]");
      s.position[order[k]] = Eigen::Vector3d(x[0], x[1], x[2]);
      s.confidence[order[k]] = x[3];
    }
    seq.frames.push_back(std::move(s));
  }
  return seq;
}

}  // namespace at
