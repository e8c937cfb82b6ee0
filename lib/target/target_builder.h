// The target step (the paper's shape generation and "Texture Rendering"): photos
// or videos of one person -> a target profile. Per view: BlazePose landmarks and mask, the body's
// pose and the camera (fit/view_fit), the view sampled into UV space (texture/uv_texture); a
// video gives its keyframes (target/keyframes) and its median background (target/plate); the
// views fused into one texture with the mirrored fill; the background plate; a fit overlay per
// view for people to check.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "fit/view_fit.h"
#include "perception/blazepose.h"
#include "target/calibration.h"
#include "target/target_profile.h"

namespace at {

struct PosePrior;
struct ViewFit;
class GlContext;
class MeshRenderer;

// A target video gives at most this many views by default (kMaxKeyframes at most): eight views
// around a person turning once are 45 degrees apart, and each keyframe holds its frame and mask
// (about 14 MB at 1080x1920) until the end.
constexpr int kDefaultKeyframes = 8;
constexpr int kMaxKeyframes = 16;

struct TargetPhoto {
  std::string path;
  std::optional<CalibratedCamera> camera;  // from a calibration file, when there is one
};

struct TargetBuildOptions {
  std::string poseModelDir;
  BlazePoseVariant variant = BlazePoseVariant::Full;
  const PosePrior* prior = nullptr;
  int atlasSize = 1024;
  GlContext* overlayContext = nullptr;  // draws the fit overlays when given
  bool fitShape = true;                 // one body shape for all photos (else the average body)
  bool fitClothing = true;              // surface offsets for clothes and hair (surface_offsets.h)
  bool refinePoses = true;              // each view's pose refined against its person mask (silhouette_pose.h)
  int keyframes = kDefaultKeyframes;    // the views a target video gives at most (keyframes.h)
  // Robust Video Matting's model (PersonMatter::fileIn): each view's person mask becomes its
  // matte (silhouettes, texture, plate). Empty: the views' masks as they come; a missing file: the
  // same, with a warning.
  std::string matteModel;
  // A photo of the empty scene (plateFromEmptyPhoto): aligned to the first view and put behind
  // the person, instead of his place inpainted or a video's median.
  std::string emptyPlate;
  // The learned completion's network (LearnedInpainter::fileIn): the person's place in the plate
  // filled with the room by it. Empty: Telea's inpainting (kPlateInpaint); a missing file: the
  // same, with a warning.
  std::string inpaintModel;
};

struct TargetBuild {
  TargetProfile profile;
  cv::Mat texture;                 // RGB, atlasSize^2
  // Per view, its appearance image (viewAppearance, RGBA) for view-dependent rendering; empty
  // with one view, where the fused texture is that view's.
  std::vector<cv::Mat> viewAppearances;
  cv::Mat background;              // RGB, the main photo without the person
  std::vector<cv::Mat> overlays;   // BGR, per photo (empty without an overlay context)
  double coverage = 0, mirroredCoverage = 0;
  // The skin's area seen with the first 1, 3, ... views (in the views' order; the last: all).
  struct CoverageStep {
    int views = 0;
    double area = 0;
  };
  std::vector<CoverageStep> coverageByViews;
  // Per target video, which frames became views ("cam02.mp4: 8 keyframes of 100 frames: 0, 13, ...").
  std::vector<std::string> keyframeNotes;
  std::string backgroundSource;    // how the plate was made, for the report
  double silhouetteIouBefore = 0, silhouetteIouAfter = 0;  // mean over the photos, average body vs fitted shape
  double poseIouBefore = 0, poseIouAfter = 0;              // the fitted shape bare, before and after the poses' refinement
  double clothingIouBefore = 0, clothingIouAfter = 0;      // the fitted shape bare and with the clothing offsets
  double largestClothingOffset = 0;                        // metres
  double clothingSeconds = 0;                              // the clothing fit's own time
  std::vector<cv::Vec3f> viewColourGains;                  // per view, RGB (balanceViewColours)
  // The main photo's floor as found from the target's body (uncalibrated), else none.
  std::optional<ViewFloor> floor;
  std::vector<std::string> warnings;
};

// One photo as the perception step saw it.
struct TargetViewInput {
  std::string name;                // the view's name (a calibrated camera's, or the photo's stem)
  std::string photo;               // where it came from, for messages and the profile
  cv::Mat rgb;                     // CV_8UC3
  PoseLandmarks landmarks;         // with the person mask (an empty mask: every pixel may be used)
  std::optional<Camera> camera;    // from a calibration, when there is one
  int people = 1;                  // people the detector saw (more than one: a warning)
  double focalPixels = 0;          // without a camera: the photo's focal length when known (EXIF)
  // Frames of a video: `source` numbers the video (frames of one video share it and, without a
  // calibration, its camera is still fitted per frame), `frame` is the frame's number in it; the
  // builder keeps the keyframes (keyframes.h) and the frames for the median background. A photo
  // has frame -1. `photo` is then the video's file.
  int source = 0;
  int frame = -1;
};

// The target step one photo at a time (for the uvtexturefuse element and the tool alike):
// addView fits the body and the camera to each photo; finish fuses the texture and the plate.
class TargetBuilder {
 public:
  TargetBuilder(const BodyModel& m, const TargetBuildOptions& options);
  ~TargetBuilder();
  TargetBuilder(const TargetBuilder&) = delete;
  TargetBuilder& operator=(const TargetBuilder&) = delete;
  // Throws InputError naming the photo when it shows no person or the body cannot be fitted. A
  // video's frame without a person (or that cannot be fitted) is counted, not thrown: the error
  // comes at finish() when none of its frames had the person.
  void addView(const TargetViewInput& view);
  int views() const;
  // Where finish() draws the fit overlays (a context made on the caller's thread); null: none.
  void setOverlayContext(GlContext* context);
  // Throws InputError when no view was added, or a video gave no usable frame (naming it).
  TargetBuild finish();

 private:
  void addFrame(const TargetViewInput& view);
  void takeTheKeyframes(TargetBuild& b);
  void fitTheShape(TargetBuild& b);
  void refineThePoses(TargetBuild& b);
  void fitTheClothing(TargetBuild& b);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whether a file is a video by its name (.mp4, .mov, .mkv, .webm, ...).
bool isVideoFile(const std::string& path);

// A photo read and looked at (BlazePose's landmarks and mask, the people in it, the camera or
// the EXIF focal length), ready for addView. Throws InputError naming a file that is unreadable.
class TargetPhotoReader {
 public:
  explicit TargetPhotoReader(const TargetBuildOptions& options);
  ~TargetPhotoReader();
  TargetViewInput read(const TargetPhoto& photo, int source);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The whole step from image files (BlazePose run here, each photo on its own). Throws
// InputError naming the photo that is unreadable or shows no person.
TargetBuild buildTarget(const BodyModel& m, const std::vector<TargetPhoto>& photos, const TargetBuildOptions& options);
// The fitted body's part colours half over the photo (RGB in, BGR out), for people to check a fit.
cv::Mat fitOverlay(MeshRenderer& renderer, const ViewFit& fit, const cv::Mat& rgb);

// profile.json, texture.png, background.png, appearance_<n>.png per view and fit_<view>.jpg into `dir`.
void writeTarget(const TargetBuild& build, const std::string& dir);

}  // namespace at
