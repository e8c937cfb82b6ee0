#include "target/target_profile.h"

#include <filesystem>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "render/mesh_renderer.h"
#include "fit/surface_offsets.h"

namespace at {

namespace {

using nlohmann::json;

json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3d vec3(const json& j, const std::string& file, const std::string& what) {
  if (!j.is_array() || j.size() != 3) throw InputError(file, 0, what + " must be [x, y, z]");
  return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

json cameraJson(const Camera& c) {
  json K = json::array(), R = json::array();
  for (int r = 0; r < 3; ++r) {
    K.push_back({c.K(r, 0), c.K(r, 1), c.K(r, 2)});
    R.push_back({c.R(r, 0), c.R(r, 1), c.R(r, 2)});
  }
  return {{"size", {c.width, c.height}}, {"K", K}, {"R", R}, {"t", vec(c.t)}};
}

Camera cameraFrom(const json& j, const std::string& file, const std::string& where) {
  Camera c;
  const auto& size = j.at("size");
  c.width = size.at(0).get<int>();
  c.height = size.at(1).get<int>();
  if (c.width < 1 || c.height < 1) throw InputError(file, 0, where + ": camera size must be positive");
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) {
      c.K(r, k) = j.at("K").at(r).at(k).get<double>();
      c.R(r, k) = j.at("R").at(r).at(k).get<double>();
    }
  c.t = vec3(j.at("t"), file, where + ": t");
  if ((c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-4 || c.R.determinant() < 0)
    throw InputError(file, 0, where + ": R is not a rotation");
  return c;
}

}  // namespace

std::string TargetProfile::shapeText() const {
  std::string text;
  for (size_t i = 0; i < shape.size() && i < shapeNames.size(); ++i)
    text += (text.empty() ? "" : ",") + shapeNames[i] + "=" + std::to_string(shape[i]);
  return text;
}

std::vector<AppearanceView> loadAppearanceViews(const TargetProfile& p, const std::string& dir, cv::Size atlasSize) {
  std::vector<AppearanceView> views;
  for (const TargetView& v : p.views) {
    if (v.appearance.empty()) continue;
    const std::string path = dir + "/" + v.appearance;
    AppearanceView a;
    a.rgba = loadRgbaImage(path);
    if (a.rgba.size() != atlasSize)
      throw InputError(path, 0, std::to_string(a.rgba.cols) + "x" + std::to_string(a.rgba.rows) + ", the texture " +
                                    std::to_string(atlasSize.width) + "x" + std::to_string(atlasSize.height));
    a.pose = v.pose;
    a.translation = v.translation;
    a.camera = v.camera;
    views.push_back(std::move(a));
  }
  return views;
}

void saveTargetProfile(const TargetProfile& p, const std::string& dir) {
  std::filesystem::create_directories(dir);
  json views = json::array();
  for (const auto& v : p.views) {
    json pose = json::array();
    for (const auto& r : v.pose) pose.push_back(vec(r));
    json view = {{"name", v.name}, {"photo", v.photo}, {"camera", cameraJson(v.camera)}, {"rotations", pose},
                 {"translation", vec(v.translation)}};
    if (!v.appearance.empty()) view["appearance"] = v.appearance;
    views.push_back(view);
  }
  json offsetsMm = json::array();
  for (float d : p.surfaceOffsets) offsetsMm.push_back(std::round(d * 1e4) / 10);  // 0.1 mm
  const json doc = {{"format", "actiontransfer.target"},
                    {"version", 1},
                    {"body_model", p.bodyModel},
                    {"shape", p.shape},
                    {"shape_names", p.shapeNames},
                    {"bone_lengths", p.boneLengths},
                    {"views", views},
                    {"main_view", p.mainView},
                    {"floor_anchor", vec(p.floorAnchor)},
                    {"ankle_height", p.ankleHeight},
                    {"stature", p.stature},
                    {"surface_offsets_mm", offsetsMm},
                    {"texture", p.texture},
                    {"background", p.background}};
  const std::string file = dir + "/profile.json";
  std::ofstream out(file);
  if (!out) throw InputError(file, 0, "cannot write");
  out << doc.dump(1) << "\n";
  out.close();
  if (!out) throw InputError(file, 0, "cannot write (disk full?)");
}

TargetProfile loadTargetProfile(const std::string& dir) {
  const std::string file = dir + "/profile.json";
  std::ifstream in(file);
  if (!in) throw InputError(file, 0, "no target profile here (actiontransfer target makes one)");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parseTargetProfile(text, file);
}

TargetProfile parseTargetProfile(const std::string& text, const std::string& file) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(file, 0, std::string("not JSON: ") + e.what());
  }
  if (doc.value("format", "") != "actiontransfer.target") throw InputError(file, 0, "not an actiontransfer target profile");
  TargetProfile p;
  try {
    p.bodyModel = doc.at("body_model").get<std::string>();
    p.shape = doc.at("shape").get<std::vector<double>>();
    p.shapeNames = doc.value("shape_names", std::vector<std::string>{});
    if (!p.shapeNames.empty() && p.shapeNames.size() != p.shape.size())
      throw InputError(file, 0, "shape_names and shape differ in length");
    p.boneLengths = doc.value("bone_lengths", std::map<std::string, double>{});
    int index = 0;
    for (const auto& v : doc.at("views")) {
      const std::string where = "views[" + std::to_string(index++) + "]";
      TargetView view;
      view.name = v.value("name", "");
      view.photo = v.value("photo", "");
      view.camera = cameraFrom(v.at("camera"), file, where);
      const auto& rotations = v.at("rotations");
      if (rotations.size() != kBodyJoints) throw InputError(file, 0, where + ": rotations must have 24 joints");
      for (int j = 0; j < kBodyJoints; ++j) view.pose[j] = vec3(rotations[j], file, where + ": rotation");
      view.translation = vec3(v.at("translation"), file, where + ": translation");
      view.appearance = v.value("appearance", "");
      if (!view.appearance.empty() && std::filesystem::path(view.appearance).filename() != view.appearance)
        throw InputError(file, 0, where + ": appearance must name a file in the profile's folder");
      p.views.push_back(view);
    }
    p.mainView = doc.value("main_view", 0);
    if (p.views.empty() || p.mainView < 0 || p.mainView >= static_cast<int>(p.views.size()))
      throw InputError(file, 0, "main_view " + std::to_string(p.mainView) + " is not one of the views");
    p.floorAnchor = vec3(doc.at("floor_anchor"), file, "floor_anchor");
    p.ankleHeight = doc.value("ankle_height", p.ankleHeight);  // absent: a typical adult's
    p.stature = doc.value("stature", p.stature);
    if (!(p.ankleHeight >= 0 && p.ankleHeight < 0.3)) throw InputError(file, 0, "ankle_height must be 0..0.3 m");
    if (!(p.stature > 0.3 && p.stature < 3)) throw InputError(file, 0, "stature must be 0.3..3 m");
    if (doc.contains("surface_offsets_mm")) {
      const auto& offsets = doc.at("surface_offsets_mm");
      if (!offsets.is_array()) throw InputError(file, 0, "surface_offsets_mm must be an array of millimetres");
      for (size_t i = 0; i < offsets.size(); ++i) {
        const double mm = offsets[i].get<double>();
        if (!(mm >= -kMaxInwardOffset * 1e3 && mm <= kMaxOutwardOffset * 1e3)) {
          char range[96];
          std::snprintf(range, sizeof range, " is %g: offsets are %g..%g mm", mm, -kMaxInwardOffset * 1e3, kMaxOutwardOffset * 1e3);
          throw InputError(file, 0, "surface_offsets_mm[" + std::to_string(i) + "]" + range);
        }
        p.surfaceOffsets.push_back(static_cast<float>(mm * 1e-3));
      }
    }
    p.texture = doc.value("texture", "texture.png");
    p.background = doc.value("background", "background.png");
  } catch (const json::exception& e) {
    throw InputError(file, 0, std::string("malformed profile: ") + e.what());
  }
  return p;
}

}  // namespace at
