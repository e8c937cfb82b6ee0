#include "target/target_builder.h"

#include <filesystem>
#include <memory>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "common/error.h"
#include "fit/view_fit.h"
#include "render/mesh_renderer.h"
#include "skeleton/bones.h"
#include "fit/pose_fitter.h"
#include "texture/uv_texture.h"

namespace at {

cv::Mat fitOverlay(MeshRenderer& renderer, const ViewFit& fit, const cv::Mat& rgb) {
  RenderSettings rs;
  rs.mode = RenderMode::Parts;
  const cv::Mat parts = renderer.render(fit.pose, fit.translation, fit.camera, rs);
  cv::Mat out;
  cv::cvtColor(rgb, out, cv::COLOR_RGB2BGR);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const cv::Vec4b p = parts.at<cv::Vec4b>(y, x);
      if (p[3] < 128) continue;
      cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
      o = cv::Vec3b((o[0] + p[2]) / 2, (o[1] + p[1]) / 2, (o[2] + p[0]) / 2);
    }
  return out;
}

TargetBuild buildTarget(const BodyModel& m, const std::vector<TargetPhoto>& photos, const TargetBuildOptions& options) {
  if (photos.empty()) throw InputError("", 0, "no photos of the target");
  TargetBuild b;
  TargetProfile& p = b.profile;
  p.bodyModel = m.name;
  p.shape = m.defaultShape();
  for (const auto& sp : m.shapeParameters) p.shapeNames.push_back(sp.name);
  const Vertices shaped = shapedVertices(m, p.shape);
  const JointPositions rest = regressJoints(m, shaped);
  {
    PoseFitter fitter(m, p.shape);
    const Skeleton restSkeleton = fitter.restSkeleton();
    const BoneLengths lengths = measureBoneLengths(restSkeleton);
    for (int j = 0; j < restSkeleton.size(); ++j)
      if (lengths.known[j]) p.boneLengths[restSkeleton.layout->joints[j]] = lengths.length[j];
  }
  const UvTexelMap map = buildUvTexelMap(m, options.atlasSize);
  const std::vector<int> mirror = buildMirrorTexels(m, map);
  std::vector<ViewSamples> samples;
  PoseTrackerOptions to;
  to.mask = true;
  to.smoothing = false;
  PoseTracker tracker(BlazePoseFiles::in(options.poseModelDir, options.variant), to);
  cv::Mat mainMask;
  std::unique_ptr<MeshRenderer> overlayRenderer;  // one for all photos
  if (options.overlayContext) overlayRenderer = std::make_unique<MeshRenderer>(*options.overlayContext, m, p.shape);
  for (size_t i = 0; i < photos.size(); ++i) {
    const TargetPhoto& photo = photos[i];
    const cv::Mat bgr = cv::imread(photo.path, cv::IMREAD_COLOR);
    if (bgr.empty()) throw InputError(photo.path, 0, "not an image OpenCV can read");
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    tracker.reset();  // every photo on its own
    const PoseLandmarks l = tracker.process(rgb, 0.0);
    if (!l.found) throw InputError(photo.path, 0, "no person found in the photo");
    if (l.region.size < 0.25 * std::max(rgb.cols, rgb.rows))
      b.warnings.push_back(photo.path + ": the person is small in the photo; the texture will be coarse");
    ViewFitOptions vo;
    vo.prior = options.prior;
    std::optional<Camera> known;
    if (photo.camera) known = photo.camera->camera;
    ViewFit fit;
    try {
      fit = fitView(m, p.shape, l, rgb.cols, rgb.rows, known, vo);
    } catch (const std::exception& e) {
      throw InputError(photo.path, 0, e.what());
    }
    if (fit.reprojectionRms > 0.05 * l.region.size)
      b.warnings.push_back(photo.path + ": the body fits the landmarks loosely (" + std::to_string(fit.reprojectionRms) + " px)");
    TargetView view;
    view.name = photo.camera ? photo.camera->name : std::filesystem::path(photo.path).stem().string();
    view.photo = photo.path;
    view.camera = fit.camera;
    view.pose = fit.pose;
    view.translation = fit.translation;
    p.views.push_back(view);
    TextureView tv;
    tv.rgb = rgb;
    tv.camera = fit.camera;
    const PosedSkeleton posed = forwardKinematics(m, rest, fit.pose, fit.translation);
    tv.skin = skin(m, shaped, rest, posed, fit.pose);
    tv.personMask = l.mask > 0.5;
    samples.push_back(sampleView(m, map, tv));
    if (i == 0) {
      mainMask = tv.personMask;
      // Where the target stood: between the ankles, on the lowest skin point.
      const Eigen::Vector3d feet = 0.5 * (posed.joints[7] + posed.joints[8]);
      p.floorAnchor = Eigen::Vector3d(feet.x(), tv.skin.col(1).minCoeff(), feet.z());
      // The plate: the person (and a margin) inpainted away.
      cv::Mat hole;
      cv::dilate(mainMask, hole, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
      cv::inpaint(rgb, hole, b.background, 7, cv::INPAINT_TELEA);
    }
    if (overlayRenderer) b.overlays.push_back(fitOverlay(*overlayRenderer, fit, rgb));
  }
  const FusedTexture fused = fuseViews(map, samples, mirror);
  b.texture = fused.atlas;
  b.coverage = fused.coverage;
  b.mirroredCoverage = fused.mirroredCoverage;
  p.mainView = 0;
  return b;
}

void writeTarget(const TargetBuild& b, const std::string& dir) {
  saveTargetProfile(b.profile, dir);
  cv::Mat bgr;
  cv::cvtColor(b.texture, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite(dir + "/" + b.profile.texture, bgr)) throw InputError(dir + "/" + b.profile.texture, 0, "cannot write");
  cv::cvtColor(b.background, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite(dir + "/" + b.profile.background, bgr))
    throw InputError(dir + "/" + b.profile.background, 0, "cannot write");
  for (size_t i = 0; i < b.overlays.size() && i < b.profile.views.size(); ++i)
    cv::imwrite(dir + "/fit_" + b.profile.views[i].name + ".jpg", b.overlays[i]);
}

}  // namespace at
