#include "target/target_builder.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>

#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/image_file.h"
#include "fit/view_fit.h"
#include "render/mesh_renderer.h"
#include "skeleton/bones.h"
#include "fit/pose_fitter.h"
#include "fit/shape_fit.h"
#include "fit/silhouette_pose.h"
#include "fit/surface_offsets.h"
#include "perception/person_matter.h"
#include "target/photo_exif.h"
#include "target/keyframes.h"
#include "target/learned_inpaint.h"
#include "target/plate.h"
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

struct TargetBuilder::Impl {
  const BodyModel& m;
  TargetBuildOptions options;
  TargetBuild build;
  struct Fitted {
    TargetViewInput input;
    ViewFit fit;
    double sharpness = 1;  // a video's keyframe is fitted at finish, once it is known to be kept
    bool matted = false;   // its mask is the matte: sharp, so only its surely-person part gives colour
  };
  std::vector<Fitted> fitted;  // the photos, fitted as they come
  // A target video: its keyframes so far, its frames for the background, and what its frames were like.
  struct Video {
    std::string file;
    KeyframeSelector selector;
    std::vector<Fitted> keyframes;  // by the selector's slot
    BackgroundSamples background;
    int frames = 0, withPerson = 0;
    std::vector<int> cutOff, blurred, crowded;
    std::vector<double> sharpness;  // per frame with the person
    std::vector<int> found;         // the frames with the person
    std::map<int, int> crowdSize;  // most people seen in one frame
    int person = 0;                // the identity followed (0: not tracked)
    explicit Video(int keyframes) : selector(keyframes) {}
  };
  std::map<int, Video> videos;
  std::vector<int> sourceOrder;  // sources in the order they first came
  int photos = 0;
  Impl(const BodyModel& model, const TargetBuildOptions& o) : m(model), options(o) {}
  std::unique_ptr<PersonMatter> matter;
  bool matterOpened = false;
  std::unique_ptr<PlateFiller> filler;  // opened for the first plate
  // The person's place (and what a video never showed) filled; `how` says how, for the report.
  cv::Mat inpaint(const cv::Mat& rgb, const cv::Mat& hole, std::vector<std::string>& warnings, std::string& how) {
    if (!filler) {
      filler = std::make_unique<PlateFiller>(options.inpaintModel);
      if (!filler->warning().empty()) warnings.push_back(filler->warning());
    }
    how = filler->method();
    return filler->fill(rgb, hole);
  }
  // A view's BlazePose mask -> the matte's part of the person (a still: its states settled on it).
  bool matte(TargetViewInput& in, std::vector<std::string>& warnings) {
    if (options.matteModel.empty() || !in.landmarks.found || in.landmarks.mask.empty()) return false;
    if (!matterOpened) {
      matterOpened = true;
      try {
        matter = std::make_unique<PersonMatter>(options.matteModel);
      } catch (const std::exception& e) {
        warnings.push_back(std::string(e.what()) + "; the silhouettes, texture and plate use BlazePose's coarse person mask");
      }
    }
    if (!matter) return false;
    in.landmarks.mask = matter->matteStill(in.rgb, in.landmarks.region, in.landmarks.mask);
    return true;
  }
  void noteSource(int source) {
    if (std::find(sourceOrder.begin(), sourceOrder.end(), source) == sourceOrder.end()) sourceOrder.push_back(source);
  }
  // Calibrated photos show one moment (the cameras are the calibration's, taken together):
  // fitted as one body in one pose, whose size the views triangulate. False when the views are
  // not that (video keyframes are moments of their own) or do not agree (said in a warning).
  bool momentRefused = false;  // the views did not agree once: not tried again (nor warned twice)
  bool oneMoment() const {
    if (fitted.size() < 2 || momentRefused) return false;
    for (const Fitted& f : fitted)
      if (!f.input.camera || f.input.frame >= 0) return false;
    return true;
  }
  bool fitTheMoment(const std::vector<double>& shape, TargetBuild& b) {
    if (!oneMoment()) return false;
    std::vector<MomentView> views;
    for (const Fitted& f : fitted) views.push_back({&f.input.landmarks, *f.input.camera});
    ViewFitOptions vo;
    vo.prior = options.prior;
    MomentFit moment;
    try {
      moment = fitMoment(m, shape, views, fitted[0].fit, vo);
    } catch (const std::exception& e) {
      b.warnings.push_back(fitted[0].input.photo + " and the other calibrated photos: " + e.what() + "; each photo is fitted on its own");
      momentRefused = true;
      return false;
    }
    for (std::size_t v = 0; v < fitted.size(); ++v) {
      ViewFit& fit = fitted[v].fit;
      fit.pose = moment.pose;
      fit.translation = moment.translation;
      fit.camera = *fitted[v].input.camera;
      fit.camera.width = fitted[v].input.rgb.cols;
      fit.camera.height = fitted[v].input.rgb.rows;
      fit.reprojectionRms = moment.reprojectionRms[v];
    }
    return true;
  }
  ViewFit fitOne(const TargetViewInput& in, const std::vector<double>& shape) const {
    ViewFitOptions vo;
    vo.prior = options.prior;
    vo.focalPixels = in.focalPixels;
    try {
      return fitView(m, shape, in.landmarks, in.rgb.cols, in.rgb.rows, in.camera, vo);
    } catch (const std::exception& e) {
      throw InputError(in.photo, 0, (in.frame >= 0 ? "frame " + std::to_string(in.frame) + ": " : std::string()) + e.what());
    }
  }
};

TargetBuilder::TargetBuilder(const BodyModel& m, const TargetBuildOptions& options) : impl_(std::make_unique<Impl>(m, options)) {
  TargetProfile& p = impl_->build.profile;
  p.bodyModel = m.name;
  p.shape = m.defaultShape();
  for (const auto& sp : m.shapeParameters) p.shapeNames.push_back(sp.name);
}

TargetBuilder::~TargetBuilder() = default;

void TargetBuilder::setOverlayContext(GlContext* context) { impl_->options.overlayContext = context; }

int TargetBuilder::views() const {
  int n = static_cast<int>(impl_->fitted.size());
  for (const auto& [source, v] : impl_->videos) n += static_cast<int>(v.keyframes.size());
  return n;
}

void TargetBuilder::addView(const TargetViewInput& in) {
  if (in.frame >= 0) return addFrame(in);
  TargetBuild& b = impl_->build;
  const PoseLandmarks& l = in.landmarks;
  if (in.rgb.empty() || in.rgb.type() != CV_8UC3) throw InputError(in.photo, 0, "not an RGB image");
  if (!l.found) throw InputError(in.photo, 0, "no person found in the photo");
  if (impl_->photos >= 8) throw InputError(in.photo, 0, "at most 8 photos make a target");
  if (in.people > 1)
    b.warnings.push_back(in.photo + ": " + std::to_string(in.people) +
                         " people in the photo; the target is the most likely one, the others may mark the texture");
  if (l.region.size < 0.25 * std::max(in.rgb.cols, in.rgb.rows))
    b.warnings.push_back(in.photo + ": the person is small in the photo; the texture will be coarse");
  Impl::Fitted f{in, {}, 1.0};
  f.matted = impl_->matte(f.input, b.warnings);
  f.fit = impl_->fitOne(in, b.profile.shape);
  if (f.fit.reprojectionRms > 0.05 * l.region.size)
    b.warnings.push_back(in.photo + ": the body fits the landmarks loosely (" + std::to_string(f.fit.reprojectionRms) + " px)");
  impl_->noteSource(in.source);
  impl_->fitted.push_back(std::move(f));
  ++impl_->photos;
}

// A video's frame: counted, offered to the keyframe choice, kept for the background.
void TargetBuilder::addFrame(const TargetViewInput& in) {
  if (in.rgb.empty() || in.rgb.type() != CV_8UC3) throw InputError(in.photo, 0, "frame " + std::to_string(in.frame) + ": not an RGB image");
  auto it = impl_->videos.find(in.source);
  if (it == impl_->videos.end()) {
    it = impl_->videos.emplace(in.source, Impl::Video(std::clamp(impl_->options.keyframes, 1, kMaxKeyframes))).first;
    it->second.file = in.photo;
    impl_->noteSource(in.source);
  }
  Impl::Video& v = it->second;
  ++v.frames;
  const PoseLandmarks& l = in.landmarks;
  if (in.people > 1) {
    v.crowded.push_back(in.frame);
    v.crowdSize[in.people]++;
  }
  if (!l.found) {
    // Nobody here: the whole room, unless somebody else is (the detector saw people).
    if (in.people == 0) v.background.add(in.rgb, cv::Mat::zeros(in.rgb.size(), CV_8U));
    return;
  }
  ++v.withPerson;
  v.found.push_back(in.frame);
  if (l.person > 0) v.person = l.person;
  const int w = in.rgb.cols, h = in.rgb.rows;
  const cv::Rect box = personBox(l, w, h);
  const double sharpness = frameSharpness(in.rgb, box);
  const bool cut = cutOffByFrameEdge(l, w, h);
  if (cut) v.cutOff.push_back(in.frame);
  if (sharpness < kBlurredSharpness) v.blurred.push_back(in.frame);
  v.sharpness.push_back(sharpness);
  // Where the person is, with a margin for the mask's soft edge and the shadow at the feet.
  cv::Mat covered;
  if (!l.mask.empty()) {
    covered = l.mask > 0.5;
  } else {
    covered = cv::Mat::zeros(h, w, CV_8U);
    cv::rectangle(covered, box, cv::Scalar(255), cv::FILLED);
  }
  const int grow = 2 * std::max(3, static_cast<int>(0.01 * box.height)) + 1;
  cv::dilate(covered, covered, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(grow, grow)));
  v.background.add(in.rgb, covered);
  // A frame the edge cuts counts as a blurry one in the choice: an uncut frame alike wins.
  const int slot = v.selector.offer(describeView(l, cut ? 0.25 * sharpness : sharpness));
  if (slot < 0) return;
  Impl::Fitted f{in, {}, sharpness};
  f.input.rgb = in.rgb.clone();  // the caller's buffer may be reused
  if (!l.mask.empty()) f.input.landmarks.mask = l.mask.clone();
  if (slot == static_cast<int>(v.keyframes.size())) v.keyframes.push_back(std::move(f));
  else v.keyframes[slot] = std::move(f);
}

// One shape for every photo (silhouettes and joints), then each photo's pose and camera again
// with that body.
void TargetBuilder::fitTheShape(TargetBuild& b) {
  std::vector<ShapeFitView> views;
  for (const Impl::Fitted& f : impl_->fitted) {
    if (f.input.landmarks.mask.empty()) return;  // no silhouettes: keep the average body
    ShapeFitView v;
    v.camera = f.fit.camera;
    v.pose = f.fit.pose;
    v.translation = f.fit.translation;
    v.mask = f.input.landmarks.mask > 0.5;
    imageJointTargets(f.input.landmarks, ViewFitOptions{}.minVisibility, v.joints, v.confidence);
    views.push_back(v);
  }
  ShapeFitOptions so;
  so.sharedPlacement = impl_->fitted.size() > 1;
  for (const Impl::Fitted& f : impl_->fitted) so.sharedPlacement = so.sharedPlacement && f.input.camera.has_value();
  const ShapeFit s = fitShape(impl_->m, b.profile.shape, views, so);
  b.silhouetteIouBefore = s.iouBefore;
  b.silhouetteIouAfter = s.iouAfter;
  b.profile.shape = s.shape;
  if (impl_->fitTheMoment(s.shape, b)) return;
  for (Impl::Fitted& f : impl_->fitted) {
    ViewFitOptions vo;
    vo.prior = impl_->options.prior;
    vo.focalPixels = f.input.focalPixels;
    try {
      f.fit = fitView(impl_->m, s.shape, f.input.landmarks, f.input.rgb.cols, f.input.rgb.rows, f.input.camera, vo);
    } catch (const std::exception& e) {
      throw InputError(f.input.photo, 0, e.what());
    }
  }
}

// Each moment's pose against its views' person masks, before the clothing is fitted over it: the
// landmarks put limbs a few centimetres off, and clothing fitted over that error would carry it
// (an arm's offsets swollen on one side), as would the texture sampled through it. Calibrated
// photos of one moment share one pose, refined in all their views; every other view is a moment
// of its own.
void TargetBuilder::refineThePoses(TargetBuild& b) {
  const BodyModel& m = impl_->m;
  const Vertices shaped = shapedVertices(m, b.profile.shape);
  const JointPositions rest = regressJoints(m, shaped);
  const bool oneMoment = impl_->oneMoment();
  std::vector<std::vector<Impl::Fitted*>> moments;
  for (Impl::Fitted& f : impl_->fitted) {
    if (f.input.landmarks.mask.empty()) return;  // no silhouettes: the landmarks' poses
    if (!oneMoment || moments.empty()) moments.emplace_back();
    moments.back().push_back(&f);
  }
  double before = 0, after = 0;
  int views = 0;
  for (const std::vector<Impl::Fitted*>& moment : moments) {
    std::vector<SilhouetteView> masks;
    for (const Impl::Fitted* f : moment) masks.push_back({f->fit.camera, f->input.landmarks.mask > 0.5});
    const ViewFit& fit = moment[0]->fit;
    const SilhouettePoseFit refined = refinePoseToSilhouettes(m, shaped, rest, fit.pose, fit.translation, masks);
    for (Impl::Fitted* f : moment) f->fit.pose = refined.pose, f->fit.translation = refined.translation;
    before += refined.iouBefore * masks.size(), after += refined.iouAfter * masks.size(), views += masks.size();
  }
  if (views) b.poseIouBefore = before / views, b.poseIouAfter = after / views;
}

// Clothes and hair: offsets over the fitted shape from every view's person mask, its pose and
// camera held.
void TargetBuilder::fitTheClothing(TargetBuild& b) {
  std::vector<ShapeFitView> views;
  for (const Impl::Fitted& f : impl_->fitted) {
    if (f.input.landmarks.mask.empty()) return;  // no silhouettes: the bare body
    ShapeFitView v;
    v.camera = f.fit.camera;
    v.pose = f.fit.pose;
    v.translation = f.fit.translation;
    v.mask = f.input.landmarks.mask > 0.5;
    views.push_back(v);
  }
  const auto start = std::chrono::steady_clock::now();
  const SurfaceOffsetFit fit = fitSurfaceOffsets(impl_->m, b.profile.shape, views);
  b.clothingSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  b.clothingIouBefore = fit.iouBefore;
  b.clothingIouAfter = fit.iouAfter;
  b.profile.surfaceOffsets = fit.offsets;
  b.largestClothingOffset = 0;
  for (float d : fit.offsets) b.largestClothingOffset = std::max(b.largestClothingOffset, static_cast<double>(d));
}

// The videos' keyframes fitted and put among the photos, every input's views in the order the
// inputs came (a video's most frontal, sharpest keyframe first); what the frames were like, said.
void TargetBuilder::takeTheKeyframes(TargetBuild& b) {
  std::vector<Impl::Fitted> views;
  for (int source : impl_->sourceOrder) {
    for (Impl::Fitted& f : impl_->fitted)
      if (f.input.source == source) views.push_back(std::move(f));
    auto it = impl_->videos.find(source);
    if (it == impl_->videos.end()) continue;
    Impl::Video& v = it->second;
    const std::string& file = v.file;
    if (v.withPerson == 0) throw InputError(file, 0, "nobody found in any of its " + std::to_string(v.frames) + " frames");
    if (v.withPerson * 2 < v.frames) {
      std::vector<int> missing;
      for (int f = 0, k = 0; f < v.frames; ++f) {
        while (k < static_cast<int>(v.found.size()) && v.found[k] < f) ++k;
        if (k == static_cast<int>(v.found.size()) || v.found[k] != f) missing.push_back(f);
      }
      b.warnings.push_back(file + ": the person is found in only " + std::to_string(v.withPerson) + " of " + std::to_string(v.frames) +
                           " frames (not in " + frameRanges(missing) + ")");
    }
    if (!v.crowded.empty()) {
      int most = v.crowdSize.rbegin()->first;
      b.warnings.push_back(file + ": " + std::to_string(most) + " people in frames " + frameRanges(v.crowded) +
                           "; the target is " + (v.person > 0 ? "person " + std::to_string(v.person) : std::string("the most likely one")) +
                           " (--person chooses; 'actiontransfer track' numbers them)");
    }
    if (static_cast<int>(v.cutOff.size()) == v.withPerson)
      b.warnings.push_back(file + ": the frame's edge cuts the person off in every frame (" + frameRanges(v.cutOff) +
                           "); what it hides is filled in, not seen");
    else if (!v.cutOff.empty())
      b.warnings.push_back(file + ": the frame's edge cuts the person off in frames " + frameRanges(v.cutOff) +
                           " (used only where no whole view is alike)");
    if (static_cast<int>(v.blurred.size()) == v.withPerson)
      b.warnings.push_back(file + ": blurred throughout (frames " + frameRanges(v.blurred) +
                           "): the texture will be soft; a video with less motion or a faster shutter gives more detail");
    else if (!v.blurred.empty() && static_cast<int>(v.blurred.size()) * 4 >= v.withPerson)
      b.warnings.push_back(file + ": blurred frames " + frameRanges(v.blurred) + " (sharper ones are preferred)");
    std::vector<ViewDescriptor> kept = v.selector.kept();
    std::vector<int> frames;
    int fittedHere = 0;
    for (int slot : viewOrder(kept)) {
      Impl::Fitted& f = v.keyframes[slot];
      f.matted = impl_->matte(f.input, b.warnings);
      try {
        f.fit = impl_->fitOne(f.input, b.profile.shape);
      } catch (const InputError& e) {
        b.warnings.push_back(std::string(e.what()) + "; that keyframe is left out");
        continue;
      }
      frames.push_back(f.input.frame);
      ++fittedHere;
      views.push_back(std::move(f));
    }
    if (fittedHere == 0) throw InputError(file, 0, "the body could not be fitted to any keyframe");
    std::vector<double> sharp = v.sharpness;
    std::nth_element(sharp.begin(), sharp.begin() + sharp.size() / 2, sharp.end());
    char median[64];
    std::snprintf(median, sizeof median, "; median sharpness %.2f", sharp[sharp.size() / 2]);
    b.keyframeNotes.push_back(file + ": " + std::to_string(fittedHere) + " keyframes of " + std::to_string(v.frames) +
                              " frames (" + std::to_string(v.withPerson) + " with the person" + median + "): " + frameRanges(frames));
  }
  impl_->fitted = std::move(views);
  impl_->videos.clear();  // their frames are the views' now; the background samples stay below
}

namespace {

// The plate of a fixed camera's video: the median of its frames where the person does not stand,
// what no frame shows inpainted. Empty when `main` is a photo or the camera moved.
cv::Mat videoPlate(const TargetViewInput& main, std::map<int, BackgroundSamples>& backgrounds, std::string& how,
                   const std::function<cv::Mat(const cv::Mat&, const cv::Mat&)>& inpaint) {
  if (main.frame < 0) return {};
  auto it = backgrounds.find(main.source);
  if (it == backgrounds.end() || it->second.size() < 3) return {};
  const BackgroundSamples& samples = it->second;
  const MedianBackground median = samples.median(std::min(3, samples.size()));
  const double stray = samples.stray();
  const auto number = [](const char* format, double value) {
    char text[32];
    std::snprintf(text, sizeof text, format, value);
    return std::string(text);
  };
  if (stray > kMovingCameraStray) {
    how = main.photo + ", frame " + std::to_string(main.frame) + " with the person inpainted (the camera moves: its frames differ by " +
          number("%.1f", stray) + " levels)";
    return {};
  }
  const cv::Mat unseen = median.seen == 0;
  how = main.photo + ": the median of " + std::to_string(samples.size()) + " frames where the person is not (" +
        number("%.1f", 100.0 * cv::countNonZero(unseen) / unseen.total()) + "% of the picture never clear, inpainted)";
  return inpaint(median.plate, unseen);
}

}  // namespace

TargetBuild TargetBuilder::finish() {
  if (impl_->fitted.empty() && impl_->videos.empty()) throw InputError("", 0, "no photos of the target");
  const BodyModel& m = impl_->m;
  TargetBuild b = impl_->build;
  TargetProfile& p = b.profile;
  std::map<int, BackgroundSamples> backgrounds;
  for (auto& [source, v] : impl_->videos) backgrounds.emplace(source, std::move(v.background));
  takeTheKeyframes(b);
  impl_->fitTheMoment(b.profile.shape, b);
  if (impl_->options.fitShape) fitTheShape(b);
  if (impl_->options.refinePoses) refineThePoses(b);
  if (impl_->options.fitClothing) fitTheClothing(b);
  // The bare body places the joints, the floor and the stature; the dressed one is what the
  // photos show, so the texture is sampled from it.
  const Vertices shaped = shapedVertices(m, p.shape);
  const Vertices dressed = withSurfaceOffsets(m, shaped, p.surfaceOffsets);
  const JointPositions rest = regressJoints(m, shaped);
  // Without a calibration each photo's world is put on the target's own floor (level, the soles at
  // y = 0), so that a motion stands where the target stood.
  for (size_t i = 0; i < impl_->fitted.size(); ++i) {
    if (impl_->fitted[i].input.camera) continue;
    const ViewFloor floor = levelViewOnFloor(m, shaped, rest, impl_->fitted[i].fit);
    if (i == 0) b.floor = floor;
  }
  {
    double sole = std::numeric_limits<double>::infinity(), top = -sole;
    for (int v = 0; v < shaped.rows(); ++v) {
      sole = std::min(sole, static_cast<double>(shaped(v, 1)));
      top = std::max(top, static_cast<double>(shaped(v, 1)));
    }
    p.ankleHeight = std::clamp(0.5 * (rest[7].y() + rest[8].y()) - sole, 0.0, 0.29);
    p.stature = std::clamp(top - sole, 0.31, 2.99);
  }
  {
    PoseFitter fitter(m, p.shape);
    const Skeleton restSkeleton = fitter.restSkeleton();
    const BoneLengths lengths = measureBoneLengths(restSkeleton);
    for (int j = 0; j < restSkeleton.size(); ++j)
      if (lengths.known[j]) p.boneLengths[restSkeleton.layout->joints[j]] = lengths.length[j];
  }
  const UvTexelMap map = buildUvTexelMap(m, impl_->options.atlasSize);
  const std::vector<int> mirror = buildMirrorTexels(m, map);
  std::vector<ViewSamples> samples;
  std::unique_ptr<MeshRenderer> overlayRenderer;  // one for all photos
  if (impl_->options.overlayContext) {
    overlayRenderer = std::make_unique<MeshRenderer>(*impl_->options.overlayContext, m, p.shape);
    overlayRenderer->setSurfaceOffsets(p.surfaceOffsets);
  }
  for (size_t i = 0; i < impl_->fitted.size(); ++i) {
    const TargetViewInput& in = impl_->fitted[i].input;
    const ViewFit& fit = impl_->fitted[i].fit;
    TargetView view;
    view.name = in.name;
    view.photo = in.frame >= 0 ? in.photo + "#frame=" + std::to_string(in.frame) : in.photo;
    view.camera = fit.camera;
    view.pose = fit.pose;
    view.translation = fit.translation;
    p.views.push_back(view);
    TextureView tv;
    tv.rgb = in.rgb;
    tv.camera = fit.camera;
    const PosedSkeleton posed = forwardKinematics(m, rest, fit.pose, fit.translation);
    tv.skin = skin(m, dressed, rest, posed, fit.pose);
    // A matte's edge half person, half room: the texture takes colour where it is surely him.
    if (!in.landmarks.mask.empty()) tv.personMask = in.landmarks.mask > (impl_->fitted[i].matted ? 0.9 : 0.5);
    samples.push_back(sampleView(m, map, tv));
    // A blurred frame's colours weigh less than a sharp one's where both see the skin.
    samples.back().weight *= std::max(0.1, impl_->fitted[i].sharpness);
    if (i == 0) {
      // Where the target stood: between the ankles, on the lowest skin point.
      const Eigen::Vector3d feet = 0.5 * (posed.joints[7] + posed.joints[8]);
      p.floorAnchor = Eigen::Vector3d(feet.x(), skin(m, shaped, rest, posed, fit.pose).col(1).minCoeff(), feet.z());
      // The plate: the person (and a margin) inpainted away, or an empty scene's photo put behind
      // him. Where he is: his mask (a matte's faint edge, the hair, is his too), else the fitted body.
      cv::Mat person;
      if (!in.landmarks.mask.empty()) person = in.landmarks.mask > (impl_->fitted[i].matted ? 0.1 : 0.5);
      else person = depthBuffer(m, tv.skin, tv.camera) < std::numeric_limits<float>::infinity();
      cv::Mat hole;
      cv::dilate(person, hole, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
      if (!impl_->options.emptyPlate.empty()) {
        cv::Mat empty;
        cv::cvtColor(readImageFile(impl_->options.emptyPlate, cv::IMREAD_COLOR), empty, cv::COLOR_BGR2RGB);
        const EmptyPlate aligned = plateFromEmptyPhoto(in.rgb, person, empty, impl_->options.emptyPlate);
        b.background = aligned.plate;
        b.warnings.insert(b.warnings.end(), aligned.warnings.begin(), aligned.warnings.end());
        char how[160];
        std::snprintf(how, sizeof how, " (%d of %d matched features agree; the rooms %.1f levels apart after the colour match)",
                      aligned.inliers, aligned.matches, aligned.roomDifference);
        b.backgroundSource = impl_->options.emptyPlate + " aligned to " + view.photo + how;
      } else {
        std::string method;
        b.background = videoPlate(in, backgrounds, b.backgroundSource, [&](const cv::Mat& rgb, const cv::Mat& unseen) {
          return impl_->inpaint(rgb, unseen, b.warnings, method);
        });
        if (!b.background.empty()) b.backgroundSource += " (" + method + ")";
      }
      if (b.background.empty()) {
        std::string method;
        b.background = impl_->inpaint(in.rgb, hole, b.warnings, method);
        if (b.backgroundSource.empty()) b.backgroundSource = view.photo + " with the person inpainted";
        b.backgroundSource += " (" + method + ")";
      }
    }
    if (overlayRenderer) b.overlays.push_back(fitOverlay(*overlayRenderer, fit, in.rgb));
  }
  {
    cv::Mat seen = cv::Mat::zeros(map.size, map.size, CV_8U);
    double area = 0;
    for (float a : map.area) area += a;
    for (size_t k = 0; k < samples.size(); ++k) {
      seen |= samples[k].weight > 0;
      double seenArea = 0;
      for (int t = 0; t < map.size * map.size; ++t)
        if (seen.data[t]) seenArea += map.area[t];
      b.coverageByViews.push_back({static_cast<int>(k) + 1, area > 0 ? seenArea / area : 0});
    }
  }
  b.viewColourGains = balanceViewColours(samples);
  const FusedTexture fused = fuseViews(map, samples, mirror);
  b.texture = fused.atlas;
  if (samples.size() > 1)
    for (size_t i = 0; i < samples.size(); ++i) {
      b.viewAppearances.push_back(viewAppearance(samples[i], fused.atlas));
      char name[32];
      std::snprintf(name, sizeof name, "appearance_%02zu.png", i);
      p.views[i].appearance = name;
    }
  b.coverage = fused.coverage;
  b.mirroredCoverage = fused.mirroredCoverage;
  p.mainView = 0;
  return b;
}

bool isVideoFile(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* video : {".mp4", ".mov", ".mkv", ".webm", ".avi", ".m4v", ".mpg", ".mpeg", ".ogv", ".ts", ".y4m"})
    if (ext == video) return true;
  return false;
}

struct TargetPhotoReader::Impl {
  PoseTracker tracker;
  PoseDetector people;
  static PoseTrackerOptions trackerOptions() {
    PoseTrackerOptions to;
    to.mask = true;
    to.smoothing = false;
    return to;
  }
  explicit Impl(const TargetBuildOptions& o)
      : tracker(BlazePoseFiles::in(o.poseModelDir, o.variant), trackerOptions()),
        people(BlazePoseFiles::in(o.poseModelDir, o.variant).detector) {}
};

TargetPhotoReader::TargetPhotoReader(const TargetBuildOptions& options) : impl_(std::make_unique<Impl>(options)) {}
TargetPhotoReader::~TargetPhotoReader() = default;

TargetViewInput TargetPhotoReader::read(const TargetPhoto& photo, int source) {
  cv::Mat bgr;
  try {
    bgr = readImageFile(photo.path, cv::IMREAD_COLOR);
  } catch (const InputError& e) {
    std::error_code ec;
    if (isVideoFile(photo.path) && std::filesystem::file_size(photo.path, ec) > 0 && !ec)
      throw InputError(photo.path, 0, "a video: its frames are read by the tool, not as a photo");
    throw;
  }
  TargetViewInput in;
  in.photo = photo.path;
  in.source = source;
  in.name = photo.camera ? photo.camera->name : std::filesystem::path(photo.path).stem().string();
  cv::cvtColor(bgr, in.rgb, cv::COLOR_BGR2RGB);
  impl_->tracker.reset();  // every photo on its own
  in.landmarks = impl_->tracker.process(in.rgb, 0.0);
  in.people = static_cast<int>(impl_->people.detectAll(in.rgb).size());
  if (photo.camera) in.camera = photo.camera->camera;
  else if (const auto f = exifFocalPixels(photo.path, in.rgb.cols, in.rgb.rows)) in.focalPixels = *f;
  return in;
}

TargetBuild buildTarget(const BodyModel& m, const std::vector<TargetPhoto>& photos, const TargetBuildOptions& options) {
  if (photos.empty()) throw InputError("", 0, "no photos of the target");
  TargetBuilder builder(m, options);
  TargetPhotoReader reader(options);
  for (size_t i = 0; i < photos.size(); ++i) builder.addView(reader.read(photos[i], static_cast<int>(i)));
  return builder.finish();
}

void writeTarget(const TargetBuild& b, const std::string& dir) {
  saveTargetProfile(b.profile, dir);
  cv::Mat bgr;
  cv::cvtColor(b.texture, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite(dir + "/" + b.profile.texture, bgr)) throw InputError(dir + "/" + b.profile.texture, 0, "cannot write");
  for (size_t i = 0; i < b.viewAppearances.size() && i < b.profile.views.size(); ++i) {
    cv::Mat bgra;
    cv::cvtColor(b.viewAppearances[i], bgra, cv::COLOR_RGBA2BGRA);
    const std::string path = dir + "/" + b.profile.views[i].appearance;
    if (!cv::imwrite(path, bgra)) throw InputError(path, 0, "cannot write");
  }
  cv::cvtColor(b.background, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite(dir + "/" + b.profile.background, bgr))
    throw InputError(dir + "/" + b.profile.background, 0, "cannot write");
  for (size_t i = 0; i < b.overlays.size() && i < b.profile.views.size(); ++i)
    cv::imwrite(dir + "/fit_" + b.profile.views[i].name + ".jpg", b.overlays[i]);
}

}  // namespace at
