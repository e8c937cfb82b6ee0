// actiontransfer target PHOTO... -o person.target: the target step from photos (lib/target).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "body/model_file.h"
#include "cli.h"
#include "common/error.h"
#include "common/image_file.h"
#include "fit/pose_prior.h"
#include "common/text.h"
#include "perception/people_tracker.h"
#include "perception/person_matter.h"
#include "render/gl_context.h"
#include "target/learned_inpaint.h"
#include "target/target_builder.h"

namespace {

const char* kTargetUsage =
    "Usage: actiontransfer target PHOTO|VIDEO... -o DIR.target [--calibration FILE [--cameras NAME,...]] [OPTIONS]\n"
    "\n"
    "Builds a target profile from photos of one person (1 to 8; front, side and back are best) or\n"
    "videos of them (turning once in place is best), or both: BlazePose finds the person, a video's\n"
    "keyframes are chosen (views of the body not yet seen, sharp frames; --keyframes at most), the\n"
    "body model is fitted to each view (pose and camera), one body shape is fitted to all the\n"
    "silhouettes, the views are fused into the body's UV texture, and the first input without the\n"
    "person becomes the background (a fixed camera's video: the median of its frames where the\n"
    "person is not). Writes DIR/profile.json, texture.png, background.png and fit_<view>.jpg.\n"
    "\n"
    "Options:\n"
    "  -o DIR               the profile folder to write\n"
    "  --calibration FILE   OpenCV/Pose2Sim TOML: photos take the camera named by their file stem\n"
    "                       (cam01.jpg -> [cam01]), or the names given by --cameras, in order\n"
    "  --cameras A,B,...    camera names for the photos\n"
    "  --calibration-up AX  the calibration world's up axis: z (a lab floor, Pose2Sim; default), or y;\n"
    "                       a Z-up world is turned Y-up as OpenSim TRC files are (x=Y, y=Z, z=X)\n"
    "  --pose-model NAME    lite, full (default) or heavy\n"
    "  --atlas N            texture size in texels (default 1024)\n"
    "  --model FILE         body model (default: $ACTIONTRANSFER_MODEL or the built one)\n"
    "  --no-shape           keep the average body (no shape fit to the silhouettes)\n"
    "  --no-clothing        the bare body: no offsets for clothes and hair fitted to the silhouettes\n"
    "  --no-pose-refinement each view's pose as the landmarks give it (not refined against its silhouette)\n"
    "  --plate EMPTY.jpg    a photo of the scene without the person (from about the same spot): aligned\n"
    "                       to the first photo and put behind the person, the way to a clean background\n"
    "  --no-matte           BlazePose's coarse person mask for the silhouettes, texture and plate, not\n"
    "                       Robust Video Matting's matte\n"
    "  --no-learned-plate   the person's place in the plate inpainted by Telea's method (a smear), not\n"
    "                       filled with the room by the learned completion (MI-GAN)\n"
    "  --keyframes N        views a video gives at most (1-16, default 8)\n"
    "  --person P           in a video: largest (default), a number ('actiontransfer track' numbers\n"
    "                       them) or x,y: who the target is ('transfer' calls it --target-person)\n"
    "\n"
    "Example:\n"
    "  actiontransfer target front.jpg side.jpg back.jpg -o me.target\n"
    "  actiontransfer target cam01.png cam02.png --calibration Calib.toml -o man.target\n"
    "  actiontransfer target turning.mp4 -o me.target\n";

// A video of the target, frame by frame into the builder: the chosen person (PeopleTracker, with
// the mask) and how many people the frame has.
void addTargetVideo(at::TargetBuilder& builder, const std::string& video, const std::optional<at::CalibratedCamera>& camera,
                    int source, const at::TargetBuildOptions& o, const std::string& person) {
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(video, ec);
  if (ec) throw at::InputError(video, 0, "cannot read it (" + ec.message() + ")");
  if (bytes == 0) throw at::InputError(video, 0, "empty file");
  at::PeopleTrackerOptions po;
  po.pose.mask = true;
  po.pose.smoothing = false;
  po.choice = at::PersonChoice::parse(person);
  at::PeopleTracker tracker(at::BlazePoseFiles::in(o.poseModelDir, o.variant),
                            at::BlazePoseFiles::in(o.poseModelDir, at::BlazePoseVariant::Lite).landmarks, po);
  at::PoseDetector people(at::BlazePoseFiles::in(o.poseModelDir, o.variant).detector);
  FramePuller frames(decodedVideoLine(video), video);
  const std::string stem = std::filesystem::path(video).stem().string();
  Progress progress;
  cv::Mat rgb;
  GstClockTime pts = GST_CLOCK_TIME_NONE;
  int index = 0;
  while (frames.pull(rgb, [&](GstBuffer* b) { pts = GST_BUFFER_PTS(b); })) {
    at::TargetViewInput in;
    in.rgb = rgb;
    in.photo = video;
    in.source = source;
    in.frame = index;
    in.name = (camera ? camera->name : stem) + "_f" + std::to_string(index);
    if (camera) in.camera = camera->camera;
    const double seconds = GST_CLOCK_TIME_IS_VALID(pts) ? static_cast<double>(pts) / GST_SECOND : index / 30.0;
    at::PeopleFrame pf = tracker.process(rgb, seconds);
    // The tracker confirms a newcomer over a few frames in a row; the detector, run now and then,
    // counts everybody in the frame at once.
    in.people = static_cast<int>(pf.people.size());
    if (index % 5 == 0) in.people = std::max(in.people, static_cast<int>(people.detectAll(rgb).size()));
    if (pf.chosen >= 0) in.landmarks = std::move(pf.people[pf.chosen]);
    builder.addView(in);
    ++index;
    progress.update(video + ": frame " + std::to_string(index), -1);
  }
  progress.finish();
  if (index == 0) throw PipelineFailure(video + ": no video frames (empty, truncated or damaged?)");
}

}  // namespace

// The target step from the command line's options (shared by `target` and the one-shot `transfer`).
void makeTarget(const std::vector<std::string>& photos, const Args& a, const std::string& out, const char* usage) {
  const std::vector<std::string> cameraNames = at::splitList(a.get("--cameras"));
  const std::string calibration = a.get("--calibration");
  const std::string model = a.get("--model", env("ACTIONTRANSFER_MODEL", AT_DEFAULT_MODEL)), variant = a.get("--pose-model", "full");
  const std::string up = a.get("--calibration-up", "z");
  if (up != "y" && up != "z") usageError("--calibration-up: y or z", usage);
  const bool zUp = up == "z";
  const int atlas = std::atoi(a.get("--atlas", "1024").c_str());
  if (photos.empty() || out.empty()) usageError("the target step needs photos and a profile folder", usage);
  if (std::count_if(photos.begin(), photos.end(), [](const std::string& p) { return !at::isVideoFile(p); }) > 8)
    usageError("at most 8 photos", usage);
  const int keyframes = std::atoi(a.get("--keyframes", std::to_string(at::kDefaultKeyframes)).c_str());
  if (keyframes < 1 || keyframes > at::kMaxKeyframes) usageError("--keyframes must be 1..16", usage);
  const std::string person = a.get("--target-person", a.get("--person", "largest"));
  try {
    at::PersonChoice::parse(person);
  } catch (const std::exception& e) {
    usageError(std::string("--person: ") + e.what(), usage);
  }
  if (atlas < 64 || atlas > 4096) usageError("--atlas must be 64..4096", usage);
  if (!cameraNames.empty() && cameraNames.size() != photos.size())
    usageError("--cameras names " + std::to_string(cameraNames.size()) + " cameras for " + std::to_string(photos.size()) +
                   " photos",
               usage);
  if (variant != "lite" && variant != "full" && variant != "heavy") usageError("--pose-model: lite, full or heavy", usage);
  std::vector<std::string> inputs = photos;
  inputs.insert(inputs.end(), {calibration, model, a.get("--plate")});
  OutputFolder folder(out, inputs);  // an unwritable place fails now, not after the build
  at::TargetBuildOptions o;
  o.poseModelDir = env("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS);
  o.variant = variant == "lite" ? at::BlazePoseVariant::Lite : variant == "heavy" ? at::BlazePoseVariant::Heavy
                                                                                  : at::BlazePoseVariant::Full;
  o.atlasSize = atlas;
  o.fitShape = !a.flag("--no-shape");
  o.fitClothing = !a.flag("--no-clothing");
  o.refinePoses = !a.flag("--no-pose-refinement");
  o.keyframes = keyframes;
  o.emptyPlate = a.get("--plate");
  if (!o.emptyPlate.empty()) at::readImageFile(o.emptyPlate, cv::IMREAD_REDUCED_GRAYSCALE_8);  // unreadable: said now
  if (!a.flag("--no-matte")) o.matteModel = at::PersonMatter::fileIn(o.poseModelDir);
  if (!a.flag("--no-learned-plate")) o.inpaintModel = at::LearnedInpainter::fileIn(o.poseModelDir);
  const at::BodyModel m = at::loadAnyBodyModel(model);
  std::unique_ptr<at::PosePrior> prior;
  const std::string priorPath = env("ACTIONTRANSFER_PRIOR", AT_DEFAULT_PRIOR);
  if (std::filesystem::exists(priorPath)) prior = std::make_unique<at::PosePrior>(at::loadPosePrior(priorPath));
  o.prior = prior.get();
  std::unique_ptr<at::GlContext> context;
  try {
    context = at::createGlContext(at::GlBackend::Auto);
    o.overlayContext = context.get();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actiontransfer: no fit overlays (%s)\n", e.what());
  }
  std::vector<at::TargetPhoto> list;
  std::vector<at::CalibratedCamera> cameras;
  if (!calibration.empty()) {
    cameras = at::readCalibration(calibration);
    if (zUp) at::calibrationToYUp(cameras);
  }
  for (size_t i = 0; i < photos.size(); ++i) {
    at::TargetPhoto p;
    p.path = photos[i];
    if (!cameras.empty()) {
      const std::string name = cameraNames.empty() ? std::filesystem::path(photos[i]).stem().string() : cameraNames[i];
      p.camera = at::calibratedCamera(cameras, name, calibration);
    }
    list.push_back(p);
  }
  at::TargetBuilder builder(m, o);
  std::unique_ptr<at::TargetPhotoReader> reader;
  for (size_t i = 0; i < list.size(); ++i) {
    if (at::isVideoFile(list[i].path)) {
      addTargetVideo(builder, list[i].path, list[i].camera, static_cast<int>(i), o, person);
    } else {
      if (!reader) reader = std::make_unique<at::TargetPhotoReader>(o);
      builder.addView(reader->read(list[i], static_cast<int>(i)));
    }
  }
  const at::TargetBuild b = builder.finish();
  for (const auto& w : b.warnings) std::fprintf(stderr, "actiontransfer: warning: %s\n", w.c_str());
  at::writeTarget(b, folder.writePath());
  folder.commit();
  if (b.silhouetteIouAfter > 0)
    std::printf("shape fitted to the silhouettes: IoU %.3f with the average body, %.3f fitted\n", b.silhouetteIouBefore,
                b.silhouetteIouAfter);
  if (b.poseIouAfter > 0)
    std::printf("poses refined against the silhouettes: IoU %.3f from the landmarks, %.3f refined\n", b.poseIouBefore, b.poseIouAfter);
  if (b.clothingIouAfter > 0)
    std::printf("clothes and hair fitted to the silhouettes: IoU %.3f bare, %.3f dressed (at most %.0f mm over the body; %.1f s)\n",
                b.clothingIouBefore, b.clothingIouAfter, 1e3 * b.largestClothingOffset, b.clothingSeconds);
  if (b.floor)
    std::printf("floor (from the body in %s): the camera %.2f m above it, looking %.1f degrees %s\n", photos[0].c_str(),
                b.floor->cameraHeight, std::abs(b.floor->cameraPitchDegrees), b.floor->cameraPitchDegrees >= 0 ? "down" : "up");
  for (const auto& note : b.keyframeNotes) std::printf("%s\n", note.c_str());
  std::printf("%s: %zu views, texture %dx%d (seen %.0f%%, with the mirrored fill %.0f%%)\n", out.c_str(),
              b.profile.views.size(), b.texture.cols, b.texture.rows, 100 * b.coverage, 100 * b.mirroredCoverage);
  if (!b.coverageByViews.empty()) {
    std::printf("skin area seen:");
    const size_t n = b.coverageByViews.size();
    for (size_t k = 0; k < n; ++k)
      if (k == 0 || k == 2 || k + 1 == n)
        std::printf("%s %d %s %.1f%%", k ? "," : "", b.coverageByViews[k].views, b.coverageByViews[k].views == 1 ? "view" : "views",
                    100 * b.coverageByViews[k].area);
    std::printf("\n");
  }
  if (b.viewColourGains.size() > 1) {
    // The views' colours made to agree (exposure, white balance): how far apart they were.
    float low = 1, high = 1;
    for (const cv::Vec3f& g : b.viewColourGains)
      for (int c = 0; c < 3; ++c) low = std::min(low, g[c]), high = std::max(high, g[c]);
    std::printf("colours of the views balanced: gains %.2f to %.2f\n", low, high);
  }
  if (!b.backgroundSource.empty()) std::printf("background: %s\n", b.backgroundSource.c_str());
}

const std::vector<std::string>& targetOptions() {
  static const std::vector<std::string> options = {"--calibration", "--calibration-up", "--cameras", "--pose-model", "--atlas",
                                                   "--model", "--keyframes", "--target-person", "--plate"};
  return options;
}

int cmdTarget(int argc, char** argv) {
  std::vector<std::string> withValue = targetOptions();
  withValue.push_back("--output");
  withValue.push_back("--person");
  const Args a = parseArgs(argc, argv, 2, withValue, {"--no-shape", "--no-clothing", "--no-pose-refinement", "--no-matte", "--no-learned-plate"},
                            kTargetUsage, true);
  makeTarget(a.positional, a, a.outputs.empty() ? "" : a.outputs.back(), kTargetUsage);
  return 0;
}

const char* targetUsage() { return kTargetUsage; }
