// A target profile: what the target step learns about a person from their photos, in a folder
// (`person.target/`): profile.json (body model, shape, bone lengths, per-view camera and fitted
// pose, the main view, where the person stood), texture.png (the UV atlas), background.png (the
// main photo without the person). The elements and the tool read it with `target=PATH`.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "common/camera.h"

namespace at {

struct TargetView {
  std::string name;       // the photo's name (a calibrated camera's name when there is one)
  std::string photo;      // the photo's file, as given
  Camera camera;
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  // Its colour and weight per texel (AppearanceView: RGBA, relative to the profile folder) for
  // view-dependent rendering; empty: the fused texture alone (one photo, an older profile).
  std::string appearance;
};

struct TargetProfile {
  std::string bodyModel;                     // the BodyModel's name (e.g. makehuman-hm08)
  std::vector<double> shape;                 // its shape parameters, in its order
  std::vector<std::string> shapeNames;       // their names
  // "gender=0.5,age=0.5,..." as the elements' shape properties take it.
  std::string shapeText() const;
  std::map<std::string, double> boneLengths; // smpl-24 joint name -> length of the bone ending there (metres)
  std::vector<TargetView> views;
  int mainView = 0;                          // whose camera and background the output uses
  Eigen::Vector3d floorAnchor = Eigen::Vector3d::Zero();  // between the feet where the target stood (world)
  double ankleHeight = 0.08;                 // the ankle joints above the soles, standing (metres)
  double stature = 1.75;                     // the body standing, soles to the top of the head (metres)
  // Clothing and hair: per skin vertex of the body model, metres along the shaped body's normals
  // (withSurfaceOffsets); empty: the bare body. Stored in millimetres as "surface_offsets_mm".
  std::vector<float> surfaceOffsets;
  std::string texture = "texture.png";       // relative to the profile folder
  std::string background = "background.png";
};

// The views' appearance images (TargetView::appearance) with their poses and cameras, for
// MeshRenderer::setAppearanceViews; empty when no view has one. Throws InputError naming an image
// that is listed and does not load, or is not of the texture's size `atlasSize`.
struct AppearanceView;
std::vector<AppearanceView> loadAppearanceViews(const TargetProfile& p, const std::string& dir, cv::Size atlasSize);

// Writes DIR/profile.json (making DIR); the images are the caller's to write.
void saveTargetProfile(const TargetProfile& p, const std::string& dir);
// Reads DIR/profile.json; throws InputError naming the file and the field that is wrong.
// (Whether the surface offsets fit the body model is checked where the model is known.)
TargetProfile loadTargetProfile(const std::string& dir);
// The same from profile.json's text; `file` names it in errors.
TargetProfile parseTargetProfile(const std::string& text, const std::string& file);

}  // namespace at
