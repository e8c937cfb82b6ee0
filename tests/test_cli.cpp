// The command-line tool, run as a user runs it.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "motion/motion_stream.h"
#include "render/gl_context.h"
#include "render/mesh_renderer.h"
#include "target/calibration.h"
#include "target/target_profile.h"
#include "skeleton/bones.h"
#include "cli_run.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {
using Result = CliResult;
Result run(const std::string& args) { return runCli(args); }
}  // namespace

TEST(Cli, HelpShowsExamples) {
  Result r = run("retarget --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("Examples:"), std::string::npos);
  EXPECT_NE(r.output.find("--target-skeleton"), std::string::npos);
  r = run("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("retarget"), std::string::npos);
  r = run("layouts");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("h36m-17 (17 joints)"), std::string::npos);
}

TEST(Cli, RetargetWritesBvhAndJson) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  AT_DATA_FILE(target, "multiview/pose2sim_single/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc");
  const std::string bvh = writeTemp("cli.bvh", ""), json = writeTemp("cli.json", "");
  const Result r = run("retarget --motion " + walk + " --target-skeleton " + target + " -o " + bvh + " -o " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("994 frames"), std::string::npos) << r.output;
  MotionReadOptions keep;
  keep.restFrame = RestFrame::Keep;
  const SkeletonSequence a = readMotionFile(bvh, keep), b = readMotionFile(json, keep);
  ASSERT_EQ(a.frames.size(), 994u);
  ASSERT_EQ(b.frames.size(), 994u);
  // Both files hold the same motion, on the target's legs.
  const BoneLengths t = measureBoneLengths(readMotionFrame(target, 0));
  const int knee = a.layout->indexOf("left_knee");
  EXPECT_NEAR(measureBoneLengths(b.frames[500]).length[knee], t.length[knee], 1e-5);
  for (int j = 0; j < a.frames[0].size(); ++j) EXPECT_LT((a.frames[500].position[j] - b.frames[500].position[j]).norm(), 1e-4);
}

TEST(Cli, ErrorsAreClear) {
  Result r = run("retarget -o x.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--motion is required"), std::string::npos) << r.output;
  r = run("retarget --motion /no/such/file.bvh -o x.json");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("/no/such/file.bvh"), std::string::npos) << r.output;
  r = run("retarget --motion x.bvh -o out.txt");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find(".bvh or .json"), std::string::npos) << r.output;
  r = run("retarget --motion " + std::string(ACTIONTRANSFER_EXE) + " --layout smpl-99 -o out.json");
  EXPECT_NE(r.output.find("smpl-99"), std::string::npos) << r.output;
  const std::string bad = writeTemp("cli_bad.bvh", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n}\n");
  r = run("retarget --motion " + bad + " -o " + writeTemp("cli_bad.json", ""));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("cli_bad.bvh:4"), std::string::npos) << r.output;
  r = run("frobnicate");
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, PreviewDrawsEveryFile) {
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  AT_DATA_FILE(hop, "mocap/cmu/131_03.bvh");
  // Kept in the build folder (test-output/) for people to look at.
  std::system("mkdir -p test-output");
  const std::string png = "test-output/preview_walk_hop.png";
  std::remove(png.c_str());
  const Result r = run("preview " + walk + " " + hop + " -o " + png + " --figures 8");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string bytes = readText(png);
  ASSERT_GT(bytes.size(), 1000u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  // Two strips of 360 pixels: the height is in the IHDR chunk (big-endian at byte 20).
  const auto u32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(bytes[at]) << 24) | (static_cast<unsigned char>(bytes[at + 1]) << 16) |
           (static_cast<unsigned char>(bytes[at + 2]) << 8) | static_cast<unsigned char>(bytes[at + 3]);
  };
  EXPECT_EQ(u32(20), 720u);
  EXPECT_EQ(run("preview " + walk + " -o /no/such/dir/x.png").code, 1);
}

namespace {
std::string modelPath() {
  const char* m = std::getenv("ACTIONTRANSFER_MODEL");
  return m ? m : "tools/makehuman.atbm";
}
double objStature(const std::string& path) {
  std::istringstream in(readText(path));
  double lo = 1e9, hi = -1e9;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("v ", 0) != 0) continue;
    double x, y, z;
    std::sscanf(line.c_str(), "v %lf %lf %lf", &x, &y, &z);
    lo = std::min(lo, y);
    hi = std::max(hi, y);
  }
  return hi - lo;
}
}  // namespace

TEST(Cli, ModelInfoAndExport) {
  if (!fileExists(modelPath())) GTEST_SKIP() << "no body model built";
  Result r = run("model info");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("13380 skin vertices"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("left_wrist"), std::string::npos);
  EXPECT_NE(r.output.find("height"), std::string::npos);
  const std::string tall = writeTemp("tall.obj", ""), small = writeTemp("small.obj", "");
  ASSERT_EQ(run("model export --shape height=1 -o " + tall).code, 0);
  ASSERT_EQ(run("model export --shape height=0 --shape age=0.3 -o " + small).code, 0);
  EXPECT_GT(objStature(tall), objStature(small) + 0.1);
  // A pose file: three frames, the left elbow bending further each frame.
  std::string json = "{\"frames\": [";
  for (int f = 0; f < 3; ++f) {
    json += f ? ", {\"rotations\": [" : "{\"rotations\": [";
    for (int j = 0; j < 24; ++j) json += std::string(j ? ", " : "") + (j == 18 ? "[0, " + std::to_string(-0.5 * f) + ", 0]" : "[0, 0, 0]");
    json += "], \"translation\": [0, 0, " + std::to_string(0.5 * f) + "]}";
  }
  json += "]}";
  const std::string pose = writeTemp("pose.json", json);
  const std::string pattern = writeTemp("seq_%d.obj", "");
  r = run("model export --pose " + pose + " -o " + pattern);
  ASSERT_EQ(r.code, 0) << r.output;
  for (int f = 0; f < 3; ++f) {
    char name[512];
    std::snprintf(name, sizeof name, pattern.c_str(), f);
    EXPECT_TRUE(fileExists(name)) << name;
  }
  std::system("mkdir -p test-output");
  r = run("model export --pose " + pose + " --frame 2 --shape weight=0.8 -o test-output/model_posed.png");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(readText("test-output/model_posed.png").substr(1, 3), "PNG");
}

TEST(Cli, ModelErrors) {
  if (!fileExists(modelPath())) GTEST_SKIP() << "no body model built";
  Result r = run("model export --shape heigth=1 -o x.obj");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("heigth"), std::string::npos) << r.output;
  r = run("model export --shape height=7 -o x.obj");
  EXPECT_EQ(r.code, 2);
  r = run("model info --model /no/such/model.atbm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("/no/such/model.atbm"), std::string::npos) << r.output;
  const std::string pose = writeTemp("bad_pose.json", "{\"frames\": [{\"rotations\": [[0, 0, 0]]}]}");
  r = run("model export --pose " + pose + " -o " + writeTemp("bad.obj", ""));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("bad_pose.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame 0"), std::string::npos) << r.output;
  r = run("model build --makehuman /no/such/dir -o " + writeTemp("m.atbm", ""));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("/no/such/dir"), std::string::npos) << r.output;
}

TEST(Cli, TargetFromTwoCalibratedPhotosOfThePose2SimMan) {
  AT_DATA_FILE(calibration, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  const char* poseModels = std::getenv("ACTIONTRANSFER_POSE_MODELS");
  if (!poseModels || !fileExists(std::string(poseModels) + "/blazepose-full.pb")) GTEST_SKIP() << "no pose models";
  // Frame 0 of two of the calibrated videos, as photos named after their cameras.
  const std::string dir = writeTemp("p2s", "") + ".d";
  std::system(("mkdir -p " + dir).c_str());
  for (const char* cam : {"cam01", "cam02"}) {
    cv::VideoCapture video(dataDir() + "/multiview/pose2sim_single/videos/" + cam + ".mp4");
    cv::Mat frame;
    ASSERT_TRUE(video.read(frame)) << cam;
    cv::imwrite(dir + "/" + cam + ".png", frame);
  }
  Result r = run("target " + dir + "/cam01.png " + dir + "/cam02.png --calibration " + calibration + " --atlas 512 -o " + dir +
                 "/man.target");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 views"), std::string::npos) << r.output;
  // His place in the plate filled with the room: by the learned completion where the build has
  // its network, else by Telea's method with a warning that says so.
  if (fileExists(std::string(poseModels) + "/migan.onnx")) {
    EXPECT_NE(r.output.find("with the person inpainted (learned completion, MI-GAN)"), std::string::npos) << r.output;
  } else {
    EXPECT_NE(r.output.find("inpainting network not found"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("with the person inpainted (telea)"), std::string::npos) << r.output;
  }
  {  // the moment's pose refined against both photos' silhouettes before the clothing
    const size_t at = r.output.find("poses refined against the silhouettes: IoU ");
    ASSERT_NE(at, std::string::npos) << r.output;
    const double before = std::stod(r.output.substr(at + 43)), after = std::stod(r.output.substr(r.output.find(", ", at + 43) + 2));
    EXPECT_GT(after, before + 0.02) << r.output;
  }
  const at::TargetProfile p = at::loadTargetProfile(dir + "/man.target");
  ASSERT_EQ(p.views.size(), 2u);
  EXPECT_EQ(p.views[1].name, "cam02");
  auto cams = at::readCalibration(calibration);
  at::calibrationToYUp(cams);  // the lab is Z-up; profiles are in our Y-up world
  EXPECT_NEAR((p.views[1].camera.R - at::calibratedCamera(cams, "cam02", calibration).camera.R).norm(), 0, 1e-9);
  // Both views put the man at the same place in the lab (one body, two calibrated cameras).
  EXPECT_LT((p.views[0].translation - p.views[1].translation).norm(), 0.3);
  const cv::Mat texture = cv::imread(dir + "/man.target/texture.png");
  EXPECT_EQ(texture.cols, 512);
  EXPECT_FALSE(cv::imread(dir + "/man.target/background.png").empty());
  EXPECT_FALSE(cv::imread(dir + "/man.target/fit_cam01.jpg").empty());
  {  // Each photo's own colours for view-dependent rendering. Drawn in cam02 with the pose fitted
     // there, the views give back its photo more closely than the fused texture.
    ASSERT_EQ(p.views[1].appearance, "appearance_01.png");
    const cv::Mat seen = cv::imread(dir + "/man.target/appearance_01.png", cv::IMREAD_UNCHANGED);
    ASSERT_EQ(seen.type(), CV_8UC4);
    ASSERT_EQ(seen.size(), cv::Size(512, 512));
    cv::Mat alpha;
    cv::extractChannel(seen, alpha, 3);
    const double share = cv::countNonZero(alpha) / (512.0 * 512.0);
    EXPECT_GT(share, 0.1);  // one photo sees under half the skin
    EXPECT_LT(share, 0.6);
    NEED_MODEL();
    auto context = createGlContext(GlBackend::Auto);
    MeshRenderer renderer(*context, testModel(), p.shape);
    renderer.setSurfaceOffsets(p.surfaceOffsets);
    renderer.setAtlas(loadRgbaImage(dir + "/man.target/texture.png"));
    cv::Mat photo;
    cv::cvtColor(cv::imread(dir + "/cam02.png"), photo, cv::COLOR_BGR2RGB);
    Camera camera = p.views[1].camera;
    camera.width = photo.cols, camera.height = photo.rows;
    auto offPhoto = [&] {
      const cv::Mat r = renderer.render(p.views[1].pose, p.views[1].translation, camera, RenderSettings{});
      cv::Mat body, rgb, off;
      cv::extractChannel(r, body, 3);
      cv::cvtColor(r, rgb, cv::COLOR_RGBA2RGB);
      cv::absdiff(rgb, photo, off);
      return cv::mean(off, body == 255);
    };
    const cv::Scalar fused = offPhoto();
    renderer.setAppearanceViews(loadAppearanceViews(p, dir + "/man.target", cv::Size(512, 512)));
    const cv::Scalar views = offPhoto();
    const double f = (fused[0] + fused[1] + fused[2]) / 3, v = (views[0] + views[1] + views[2]) / 3;
    std::printf("the man drawn in cam02 with its fitted pose: %.1f levels off its photo with the fused texture, %.1f with the views\n", f, v);
    EXPECT_LT(v, 0.93 * f);  // 9.9 and 8.2 here: the 512-texel atlas, not the views, limits the rest
  }
  // The one-shot job: the man walks the CMU walk in cam01's view, over his lab without him.
  r = run("transfer --target " + dir + "/man.target --motion " + dataDir() + "/mocap/cmu/02_01.bvh --size 136x240 -o " + dir +
          "/walk.webm");
  ASSERT_EQ(r.code, 0) << r.output;
  cv::VideoCapture played(dir + "/walk.webm");
  int frames = 0;
  cv::Mat f;
  while (played.read(f)) {
    EXPECT_EQ(f.cols, 136);
    ++frames;
  }
  EXPECT_EQ(frames, 86);  // 343 poses at 120/s -> 30/s
  // Self-reenactment in the third camera, a few frames: one line per measure and method.
  const std::string p2s = dataDir() + "/multiview/pose2sim_single";
  r = run("eval --target " + dir + "/man.target --motion " + p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc" +
          " --calibration " + calibration + " --camera cam03 --video " + p2s + "/videos/cam03.mp4 --frames 1-3 --save-frames " +
          dir + "/eval --per-frame " + dir + "/eval.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("frames   3"), std::string::npos) << r.output;
  const std::string calibratedEval = r.output;
  for (const char* line : {"brenner  texture", "ssim     full  render", "ssim     full  reference", "ssim     full  warp",
                           "psnr     full  render", "psnr     box   warp", "ssim     box   render", "iou      body  render",
                           "ssim     mask  render", "psnr     mask  warp"})
    EXPECT_NE(r.output.find(line), std::string::npos) << line << "\n" << r.output;
  // The render lands on the man over his room: the whole frame agrees closely, the box less so.
  const double ssimFull = std::stod(r.output.substr(r.output.find("ssim     full  render") + 26));
  const double psnrFull = std::stod(r.output.substr(r.output.find("psnr     full  render") + 26));
  EXPECT_GT(ssimFull, 0.8) << r.output;
  EXPECT_GT(psnrFull, 18.0) << r.output;
  const cv::Mat rendered = cv::imread(dir + "/eval/render_0002.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(rendered.type(), CV_8UC4);
  EXPECT_EQ(rendered.size(), cv::Size(1088, 1920));
  double alphaMin, alphaMax;
  cv::Mat alpha;
  cv::extractChannel(rendered, alpha, 3);
  cv::minMaxLoc(alpha, &alphaMin, &alphaMax);
  EXPECT_EQ(alphaMin, 0);    // transparent around the body
  EXPECT_EQ(alphaMax, 255);  // the body
  EXPECT_FALSE(cv::imread(dir + "/eval/compare_0003.jpg").empty());
  // The per-frame table: a header and frames 1-3, whose box SSIM averages to the printed one.
  std::ifstream table(dir + "/eval.csv");
  std::string row;
  ASSERT_TRUE(std::getline(table, row));
  EXPECT_EQ(row.rfind("frame,ssim_box_render,", 0), 0u) << row;
  EXPECT_NE(row.find(",area_ratio"), std::string::npos) << row;
  double ssimBoxSum = 0;
  int rows = 0;
  while (std::getline(table, row)) {
    EXPECT_EQ(std::stoi(row), rows + 1) << row;
    ssimBoxSum += std::stod(row.substr(row.find(',') + 1));
    // The rendered body and the man BlazePose finds are of one size, within a third.
    const double areaRatio = std::stod(row.substr(row.rfind(',') + 1));
    EXPECT_GT(areaRatio, 0.67) << row;
    EXPECT_LT(areaRatio, 1.5) << row;
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  const double ssimBox = std::stod(r.output.substr(r.output.find("ssim     box   render") + 26));
  EXPECT_NEAR(ssimBoxSum / 3, ssimBox, 2e-4);
  // Registered on frame 0 first (--register-camera), the body covers the man better.
  EXPECT_EQ(r.output.find("registered"), std::string::npos) << r.output;
  const double iouKept = std::stod(r.output.substr(r.output.find("iou      body  render") + 26));
  const Result registered = run("eval --target " + dir + "/man.target --motion " + p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc" +
                                " --calibration " + calibration + " --camera cam03 --video " + p2s + "/videos/cam03.mp4 --frames 1-3 --register-camera");
  ASSERT_EQ(registered.code, 0) << registered.output;
  EXPECT_NE(registered.output.find("camera   cam03 registered on frame 0: the body moved "), std::string::npos) << registered.output;
  const double iouRegistered = std::stod(registered.output.substr(registered.output.find("iou      body  render") + 26));
  EXPECT_GT(iouRegistered, iouKept) << r.output << registered.output;  // 0.697 -> 0.739 on frames 1-3
  // The motion refined against the two cameras the target came from (frames 1-3), judged by the
  // third: the outline meets the man better where it was fitted; the refined motion is a smpl-24
  // skeleton of all 100 frames, which eval takes, judged in the TRC's box.
  const std::string trc = p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc";
  r = run("refine --motion " + trc + " --performer " + dir + "/man.target --calibration " + calibration + " --view cam01=" + p2s +
          "/videos/cam01.mp4,cam02=" + p2s + "/videos/cam02.mp4 --check cam03=" + p2s + "/videos/cam03.mp4 --frames 1-3 -o " + dir +
          "/refined.json");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("frames   100  (3 refined"), std::string::npos) << r.output;
  for (const char* cam : {"cam01", "cam02"}) {
    const size_t at = r.output.find(std::string("iou      ") + cam);
    ASSERT_NE(at, std::string::npos) << r.output;
    const double before = std::stod(r.output.substr(at + 18)), after = std::stod(r.output.substr(r.output.find("-> ", at) + 3));
    EXPECT_GT(after, before + 0.02) << cam << "\n" << r.output;
  }
  EXPECT_NE(r.output.find("cam03"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("judged, not fitted"), std::string::npos) << r.output;
  const at::SkeletonSequence refined = at::readMotionFile(dir + "/refined.json");
  EXPECT_EQ(refined.frames.size(), 100u);
  EXPECT_EQ(refined.layout->name, "smpl-24");
  r = run("eval --target " + dir + "/man.target --motion " + dir + "/refined.json --keypoints " + trc + " --calibration " + calibration +
          " --camera cam03 --video " + p2s + "/videos/cam03.mp4 --frames 1-3");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto frameLine = [](const std::string& out) { return out.substr(out.find("frames   "), out.find('\n', out.find("frames   ")) - out.find("frames   ")); };
  EXPECT_EQ(frameLine(r.output), frameLine(calibratedEval));  // the same box: the TRC's
  EXPECT_NE(r.output.find("iou      body  render"), std::string::npos) << r.output;
  r = run("refine --motion " + trc + " --performer " + dir + "/man.target --calibration " + calibration + " --view cam01 -o " + dir + "/x.json");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("CAM=VIDEO"), std::string::npos) << r.output;
  r = run("refine --motion " + trc + " --performer " + dir + "/man.target --calibration " + calibration + " --view cam01=" + p2s +
          "/videos/cam01.mp4 --smooth 2x -o " + dir + "/x.json");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--smooth"), std::string::npos) << r.output;
  r = run("refine --motion " + trc + " --performer " + dir + "/man.target --calibration " + calibration + " --view cam09=" + p2s +
          "/videos/cam01.mp4 -o " + dir + "/x.json");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("cam09"), std::string::npos) << r.output;
  // The one-shot form on a short clip: photos and a video of someone moving -> a playable video
  // (the profile kept beside it).
  r = run("transfer " + dir + "/cam01.png " + dir + "/cam02.png --calibration " + calibration + " --atlas 256 --motion " + p2s +
          "/videos/cam03.mp4 --size 136x240 -o " + dir + "/oneshot.mp4");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NO_THROW(at::loadTargetProfile(dir + "/oneshot.target"));
  cv::VideoCapture oneshot(dir + "/oneshot.mp4");
  frames = 0;
  while (oneshot.read(f)) ++frames;
  EXPECT_EQ(frames, 50);  // 100 frames at 60/s -> 30/s
  // In a calibrated camera: the man's own keypoints render in cam03's frame size.
  r = run("transfer --target " + dir + "/man.target --motion " + p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc" +
          " --calibration " + calibration + " --camera cam03 --size 272x480 -o " + dir + "/cam03_%03d.png");
  ASSERT_EQ(r.code, 0) << r.output;
  const cv::Mat cam03 = cv::imread(dir + "/cam03_010.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cam03.size(), cv::Size(272, 480));
  r = run("transfer --target " + dir + "/man.target --motion " + p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc" +
          " --camera cam03 -o " + dir + "/x.mp4");
  EXPECT_EQ(r.code, 2) << r.output;  // a camera needs its calibration
  r = run("eval --target " + dir + "/man.target --motion x.trc");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("eval --target " + dir + "/man.target --motion " + p2s + "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc" +
          " --calibration " + calibration + " --camera cam09 --video " + p2s + "/videos/cam03.mp4");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("cam09"), std::string::npos) << r.output;
  r = run("transfer --target " + dir + "/none.target --motion x.bvh -o y.mp4");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("profile.json"), std::string::npos) << r.output;
  // A photo without a person is an error that names it.
  cv::imwrite(dir + "/empty.png", cv::Mat(480, 640, CV_8UC3, cv::Scalar(40, 40, 40)));
  r = run("target " + dir + "/empty.png -o " + dir + "/none.target");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("empty.png: no person"), std::string::npos) << r.output;
  r = run("target -o " + dir + "/x.target");
  EXPECT_EQ(r.code, 2);
  // Two people: the target is built from the likelier one, with a warning saying so. A person
  // small in a large photo: a warning about the texture.
  const cv::Mat skier = cv::imread(dataDir() + "/images/coco_skier/000000000785.jpg");
  cv::Mat two, tiny(1600, 1600, CV_8UC3, cv::Scalar(90, 90, 90)), small;
  cv::hconcat(skier, skier, two);
  cv::imwrite(dir + "/two.png", two);
  r = run("target " + dir + "/two.png --atlas 256 -o " + dir + "/two.target");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("two.png: 2 people in the photo"), std::string::npos) << r.output;
  cv::resize(skier, small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  small.copyTo(tiny(cv::Rect(600, 600, small.cols, small.rows)));
  cv::imwrite(dir + "/tiny.png", tiny);
  r = run("target " + dir + "/tiny.png --atlas 256 -o " + dir + "/tiny.target");
  EXPECT_NE(r.output.find("tiny.png"), std::string::npos) << r.output;
  if (r.code == 0) {
    EXPECT_NE(r.output.find("small in the photo"), std::string::npos) << r.output;
  }
}

// The target from a video (issue 14): keyframes, the coverage they give, the background as the
// median of the frames, and a clear word for videos that cannot make a good target.
TEST(Cli, TargetFromAVideoOfThePose2SimMan) {
  AT_DATA_FILE(cam02, "multiview/pose2sim_single/videos/cam02.mp4");
  const char* poseModels = std::getenv("ACTIONTRANSFER_POSE_MODELS");
  if (!poseModels || !fileExists(std::string(poseModels) + "/blazepose-full.pb")) GTEST_SKIP() << "no pose models";
  const std::string dir = writeTemp("p2svideo", "") + ".d";
  std::system(("mkdir -p " + dir).c_str());
  // Half a second of cam02 at half size, and videos made from it that show the problems.
  // One encoder thread: x264's frame decisions then do not depend on the machine's core count.
  const std::string encode =
      " ! videoconvert ! video/x-raw,format=I420 ! x264enc speed-preset=ultrafast pass=qual quantizer=12 threads=1 ! mp4mux ! "
      "filesink location=";
  const auto make = [&](const std::string& line, const std::string& name) {
    ASSERT_EQ(runShell("gst-launch-1.0 -q " + line + encode + dir + "/" + name).code, 0) << name;
  };
  make("filesrc location=" + cam02 + " ! decodebin ! identity eos-after=30 ! videoconvert ! videoscale ! video/x-raw,width=540,height=960",
       "man.mp4");
  const std::string man = "filesrc location=" + dir + "/man.mp4 ! decodebin ! videoconvert";
  make("videotestsrc pattern=ball num-buffers=20 ! video/x-raw,width=320,height=240", "nobody.mp4");
  make(man + " ! videoscale ! video/x-raw,width=68,height=120 ! videoscale ! video/x-raw,width=540,height=960", "blurred.mp4");
  make(man + " ! videocrop bottom=480", "cutoff.mp4");
  // Two of him side by side, each cropped to him so that the detector sees both in every frame:
  // in the whole 540x960 frame he is a third of its height, at the detector's 224 px a figure it
  // finds in some frames and not in others, by a margin that float rounding on another CPU moves.
  // One decoder teed to both of the compositor's pads, linked before the pipeline starts (with a
  // decoder per pad the second could be linked after the canvas was fixed).
  make("compositor name=mix sink_1::xpos=300 " + man +
           " ! videocrop left=126 right=114 top=190 bottom=370 ! tee name=both both. ! queue ! mix.sink_0 both. ! queue ! mix.sink_1"
           " mix. ! video/x-raw,width=600,height=400",
       "two.mp4");

  // The frames that reached the file (the encoder may hold back the last at EOS): every one is read.
  int frames = 0;
  {
    cv::VideoCapture made(dir + "/man.mp4");
    for (cv::Mat f; made.read(f);) ++frames;
  }
  EXPECT_GE(frames, 29);
  Result r = run("target " + dir + "/man.mp4 --atlas 256 -o " + dir + "/man.target");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("8 keyframes of " + std::to_string(frames) + " frames ("), std::string::npos) << r.output;
  const at::TargetProfile p = at::loadTargetProfile(dir + "/man.target");
  ASSERT_EQ(p.views.size(), 8u);
  EXPECT_NE(p.views[0].photo.find("man.mp4#frame="), std::string::npos) << p.views[0].photo;
  EXPECT_FALSE(cv::imread(dir + "/man.target/fit_" + p.views[0].name + ".jpg").empty()) << p.views[0].name;
  // More views see more of him: the line says how much with 1, 3 and all 8.
  const size_t seenAt = r.output.find("skin area seen: 1 view ");
  ASSERT_NE(seenAt, std::string::npos) << r.output;
  double one = 0, three = 0, all = 0;
  ASSERT_EQ(std::sscanf(r.output.c_str() + seenAt, "skin area seen: 1 view %lf%%, 3 views %lf%%, 8 views %lf%%", &one, &three, &all), 3)
      << r.output;
  EXPECT_GT(one, 20.0);
  EXPECT_GE(three, one);
  EXPECT_GT(all, three);
  // The background is the room from the other frames where he stood in the first: not him, and
  // the room elsewhere as the frame shows it.
  EXPECT_NE(r.output.find("background: " + dir + "/man.mp4: the median of"), std::string::npos) << r.output;
  cv::VideoCapture video(dir + "/man.mp4");
  cv::Mat frame0;
  ASSERT_TRUE(video.read(frame0));
  const cv::Mat plate = cv::imread(dir + "/man.target/background.png");
  ASSERT_EQ(plate.size(), frame0.size());
  cv::Mat diff;
  cv::absdiff(plate, frame0, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  const cv::Rect room(0, 0, 100, 300);  // the wall and a window, left of the man
  EXPECT_LT(cv::mean(diff(room))[0], 6.0);

  // Nobody in it: an error naming the video, and no profile.
  r = run("target " + dir + "/nobody.mp4 -o " + dir + "/nobody.target");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find(dir + "/nobody.mp4: nobody found in any of its 20 frames"), std::string::npos) << r.output;
  EXPECT_FALSE(fileExists(dir + "/nobody.target/profile.json"));
  EXPECT_FALSE(fileExists(dir + "/nobody.target.part"));
  // Blurred throughout, cut off by the frame in every frame, two people: made, with a warning
  // that names the frames.
  r = run("target " + dir + "/blurred.mp4 --atlas 128 --keyframes 4 -o " + dir + "/blurred.target");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(dir + "/blurred.mp4: blurred throughout (frames "), std::string::npos) << r.output;
  r = run("target " + dir + "/cutoff.mp4 --atlas 128 --keyframes 4 -o " + dir + "/cutoff.target");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(dir + "/cutoff.mp4: the frame's edge cuts the person off in every frame ("), std::string::npos)
      << r.output;
  r = run("target " + dir + "/two.mp4 --atlas 128 --keyframes 4 -o " + dir + "/two.target");
  EXPECT_EQ(r.code, 0) << r.output;
  // Two men, and the woman by the wall behind each when the detector sees her: 2 or more.
  const size_t crowd = r.output.find(" people in frames ");
  ASSERT_NE(crowd, std::string::npos) << r.output;
  const size_t said = r.output.rfind("two.mp4: ", crowd);
  ASSERT_NE(said, std::string::npos) << r.output;
  EXPECT_GE(std::atoi(r.output.c_str() + said + 9), 2) << r.output;
  EXPECT_NE(r.output.find(" people in frames 0-"), std::string::npos) << "crowded from the first frame on\n" << r.output;
  EXPECT_NE(r.output.find("the target is person "), std::string::npos) << r.output;
  r = run("target " + dir + "/man.mp4 --keyframes 17 -o " + dir + "/x.target");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("target " + dir + "/man.mp4 --person nobody -o " + dir + "/x.target");
  EXPECT_EQ(r.code, 2) << r.output;
}
