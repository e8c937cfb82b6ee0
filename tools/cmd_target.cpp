// actiontransfer target PHOTO... -o person.target: the target step from photos (lib/target).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "body/model_file.h"
#include "cli.h"
#include "common/error.h"
#include "fit/pose_prior.h"
#include "motion/text_lines.h"
#include "render/gl_context.h"
#include "target/target_builder.h"

namespace {

const char* kTargetUsage =
    "Usage: actiontransfer target PHOTO... -o DIR.target [--calibration FILE [--cameras NAME,...]] [OPTIONS]\n"
    "\n"
    "Builds a target profile from photos of one person (1 to 8; front, side and back are best):\n"
    "BlazePose finds the person, the body model is fitted to each photo (pose and camera), one body\n"
    "shape is fitted to all the silhouettes, the photos are fused into the body's UV texture, and\n"
    "the first photo without the person becomes the background. Writes DIR/profile.json, texture.png, background.png and fit_<photo>.jpg.\n"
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
    "\n"
    "Example:\n"
    "  actiontransfer target front.jpg side.jpg back.jpg -o me.target\n"
    "  actiontransfer target cam01.png cam02.png --calibration Calib.toml -o man.target\n";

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
  if (photos.size() > 8) usageError("at most 8 photos", usage);
  if (atlas < 64 || atlas > 4096) usageError("--atlas must be 64..4096", usage);
  if (!cameraNames.empty() && cameraNames.size() != photos.size())
    usageError("--cameras names " + std::to_string(cameraNames.size()) + " cameras for " + std::to_string(photos.size()) +
                   " photos",
               usage);
  if (variant != "lite" && variant != "full" && variant != "heavy") usageError("--pose-model: lite, full or heavy", usage);
  OutputFolder folder(out);  // an unwritable place fails now, not after the build
  at::TargetBuildOptions o;
  o.poseModelDir = env("ACTIONTRANSFER_POSE_MODELS", AT_DEFAULT_POSE_MODELS);
  o.variant = variant == "lite" ? at::BlazePoseVariant::Lite : variant == "heavy" ? at::BlazePoseVariant::Heavy
                                                                                  : at::BlazePoseVariant::Full;
  o.atlasSize = atlas;
  o.fitShape = !a.flag("--no-shape");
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
  const at::TargetBuild b = at::buildTarget(m, list, o);
  for (const auto& w : b.warnings) std::fprintf(stderr, "actiontransfer: warning: %s\n", w.c_str());
  at::writeTarget(b, folder.writePath());
  folder.commit();
  if (b.silhouetteIouAfter > 0)
    std::printf("shape fitted to the silhouettes: IoU %.3f with the average body, %.3f fitted\n", b.silhouetteIouBefore,
                b.silhouetteIouAfter);
  if (b.floor)
    std::printf("floor (from the body in %s): the camera %.2f m above it, looking %.1f degrees %s\n", photos[0].c_str(),
                b.floor->cameraHeight, std::abs(b.floor->cameraPitchDegrees), b.floor->cameraPitchDegrees >= 0 ? "down" : "up");
  std::printf("%s: %zu views, texture %dx%d (seen %.0f%%, with the mirrored fill %.0f%%)\n", out.c_str(),
              b.profile.views.size(), b.texture.cols, b.texture.rows, 100 * b.coverage, 100 * b.mirroredCoverage);
}

const std::vector<std::string>& targetOptions() {
  static const std::vector<std::string> options = {"--calibration", "--calibration-up", "--cameras", "--pose-model", "--atlas",
                                                   "--model"};
  return options;
}

int cmdTarget(int argc, char** argv) {
  std::vector<std::string> withValue = targetOptions();
  withValue.push_back("--output");
  const Args a = parseArgs(argc, argv, 2, withValue, {"--no-shape"}, kTargetUsage, true);
  makeTarget(a.positional, a, a.outputs.empty() ? "" : a.outputs.back(), kTargetUsage);
  return 0;
}

const char* targetUsage() { return kTargetUsage; }
