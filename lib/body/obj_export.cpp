#include "body/obj_export.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "skeleton/layout.h"

namespace at {

std::string objText(const BodyModel& m, const Vertices& v, const std::string& comment) {
  std::string out = "# actiontransfer body model " + m.name + "\n";
  if (!comment.empty()) out += "# " + comment + "\n";
  char buf[96];
  for (int i = 0; i < m.skinVertices; ++i) {
    std::snprintf(buf, sizeof buf, "v %.6f %.6f %.6f\n", v(i, 0), v(i, 1), v(i, 2));
    out += buf;
  }
  for (const auto& uv : m.uvs) {
    std::snprintf(buf, sizeof buf, "vt %.6f %.6f\n", uv.x(), uv.y());
    out += buf;
  }
  out += "g body\n";
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& a = m.triangles[t];
    const auto& b = m.uvTriangles[t];
    std::snprintf(buf, sizeof buf, "f %d/%d %d/%d %d/%d\n", a[0] + 1, b[0] + 1, a[1] + 1, b[1] + 1, a[2] + 1, b[2] + 1);
    out += buf;
  }
  return out;
}

void writeObj(const std::string& path, const BodyModel& m, const Vertices& v, const std::string& comment) {
  std::ofstream out(path, std::ios::binary);
  const std::string text = objText(m, v, comment);
  if (!out || !out.write(text.data(), static_cast<std::streamsize>(text.size()))) throw InputError(path, 0, "cannot write the file");
}

std::string poseJsonHeader(const std::string& model, double fps) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", fps);
  const nlohmann::json names = jointLayout("smpl-24").joints;
  return "{\"format\": \"actiontransfer.body-pose\", \"version\": 1, \"model\": " + nlohmann::json(model).dump() +
         ", \"fps\": " + buf + ",\n \"joints\": " + names.dump() + ",\n \"frames\": [\n";
}

std::string poseJsonFrame(const std::vector<double>& shape, const BodyPose& rotations, const Eigen::Vector3d& translation,
                          const JointPositions& joints, bool first) {
  std::string s = first ? "  {\"shape\": [" : ",\n  {\"shape\": [";
  char buf[96];
  for (std::size_t i = 0; i < shape.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.6g", i ? ", " : "", shape[i]);
    s += buf;
  }
  s += "], \"rotations\": [";
  for (int j = 0; j < kBodyJoints; ++j) {
    std::snprintf(buf, sizeof buf, "%s[%.6f, %.6f, %.6f]", j ? ", " : "", rotations[j].x(), rotations[j].y(), rotations[j].z());
    s += buf;
  }
  std::snprintf(buf, sizeof buf, "], \"translation\": [%.6f, %.6f, %.6f], \"joints\": [", translation.x(), translation.y(),
                translation.z());
  s += buf;
  for (int j = 0; j < kBodyJoints; ++j) {
    std::snprintf(buf, sizeof buf, "%s[%.6f, %.6f, %.6f]", j ? ", " : "", joints[j].x(), joints[j].y(), joints[j].z());
    s += buf;
  }
  return s + "]}";
}

std::string poseJsonFooter() { return "\n ]\n}\n"; }

std::vector<PoseFrame> readPoseJson(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parsePoseJson(ss.str(), path);
}

std::vector<PoseFrame> parsePoseJson(const std::string& text, const std::string& path) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("invalid JSON: ") + e.what());
  }
  if (!doc.is_object() || !doc.contains("frames") || !doc["frames"].is_array() || doc["frames"].empty())
    throw InputError(path, 0, "expected {\"frames\": [{\"rotations\": [...24 x [x, y, z]], \"translation\": [x, y, z]}, ...]}");
  std::vector<PoseFrame> frames;
  for (std::size_t f = 0; f < doc["frames"].size(); ++f) {
    const auto& fr = doc["frames"][f];
    auto fail = [&](const std::string& what) { return InputError(path, 0, "frame " + std::to_string(f) + ": " + what); };
    auto vec3 = [&](const nlohmann::json& j, const char* what) {
      if (!j.is_array() || j.size() != 3) throw fail(std::string(what) + " must be [x, y, z]");
      Eigen::Vector3d v;
      for (int c = 0; c < 3; ++c) {
        if (!j[c].is_number() || !std::isfinite(j[c].get<double>())) throw fail(std::string(what) + " is not finite numbers");
        v[c] = j[c].get<double>();
      }
      return v;
    };
    if (!fr.is_object() || !fr.contains("rotations") || !fr["rotations"].is_array() || fr["rotations"].size() != kBodyJoints)
      throw fail("needs \"rotations\": 24 axis-angle vectors");
    PoseFrame p;
    for (int j = 0; j < kBodyJoints; ++j) p.rotations[j] = vec3(fr["rotations"][j], "a rotation");
    if (fr.contains("translation")) p.translation = vec3(fr["translation"], "translation");
    frames.push_back(p);
  }
  return frames;
}

}  // namespace at
