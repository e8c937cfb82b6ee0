#include "target/calibration.h"

#include <Eigen/Geometry>
#include <toml++/toml.h>

#include "common/error.h"

namespace at {

namespace {

std::vector<double> numbers(const toml::node* node) {
  std::vector<double> out;
  if (const toml::array* a = node ? node->as_array() : nullptr)
    for (const auto& v : *a) {
      const auto d = v.value<double>();
      if (!d) return {};
      out.push_back(*d);
    }
  return out;
}

}  // namespace

std::vector<CalibratedCamera> readCalibration(const std::string& path) {
  toml::table doc;
  try {
    doc = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw InputError(path, static_cast<int>(e.source().begin.line), std::string(e.description()));
  }
  std::vector<CalibratedCamera> cameras;
  for (const auto& [key, node] : doc) {
    const toml::table* t = node.as_table();
    if (!t || !t->contains("matrix")) continue;  // [metadata] and the like
    const std::string name(key.str());
    auto fail = [&](const std::string& what) { throw InputError(path, 0, "camera [" + name + "]: " + what); };
    CalibratedCamera c;
    c.name = t->contains("name") ? (*t)["name"].value_or(name) : name;
    const auto size = numbers(t->get("size"));
    if (size.size() != 2 || size[0] < 1 || size[1] < 1) fail("size must be [width, height]");
    c.camera.width = static_cast<int>(size[0]);
    c.camera.height = static_cast<int>(size[1]);
    const toml::array* rows = (*t)["matrix"].as_array();
    if (!rows || rows->size() != 3) fail("matrix must be 3 rows of 3");
    for (int r = 0; r < 3; ++r) {
      const auto row = numbers(rows->get(r));
      if (row.size() != 3) fail("matrix must be 3 rows of 3");
      for (int k = 0; k < 3; ++k) c.camera.K(r, k) = row[k];
    }
    if (c.camera.K(0, 0) <= 0 || c.camera.K(1, 1) <= 0) fail("focal lengths must be positive");
    const auto rotation = numbers(t->get("rotation")), translation = numbers(t->get("translation"));
    if (rotation.size() != 3) fail("rotation must be a Rodrigues vector of 3");
    if (translation.size() != 3) fail("translation must be 3 numbers (metres)");
    const Eigen::Vector3d r(rotation[0], rotation[1], rotation[2]);
    c.camera.R = r.norm() < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
    c.camera.t = Eigen::Vector3d(translation[0], translation[1], translation[2]);
    c.distortion = numbers(t->get("distortions"));
    c.fisheye = (*t)["fisheye"].value_or(false);
    cameras.push_back(std::move(c));
  }
  if (cameras.empty()) throw InputError(path, 0, "no camera tables (with size, matrix, rotation, translation)");
  return cameras;
}

void calibrationToYUp(std::vector<CalibratedCamera>& cameras) {
  // X_lab = M X_ours with X_lab = z, Y_lab = x, Z_lab = y.
  Eigen::Matrix3d M;
  M << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  for (auto& c : cameras) c.camera.R = c.camera.R * M;
}

const CalibratedCamera& calibratedCamera(const std::vector<CalibratedCamera>& cameras, const std::string& name,
                                         const std::string& source) {
  std::string names;
  for (const auto& c : cameras) {
    if (c.name == name) return c;
    names += (names.empty() ? "" : ", ") + c.name;
  }
  throw InputError(source, 0, "no camera " + name + " (there are: " + names + ")");
}

}  // namespace at
