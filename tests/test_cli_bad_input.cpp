// The tool on bad input, as a user meets it: damaged, empty, mislabelled and audio-only videos,
// a video whose decoder is not installed, an element that is missing, outputs that cannot be
// written. Every command ends within seconds with status 1 and one line that names the file, and
// leaves nothing under the output's name.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace {

using Result = CliResult;
Result runLine(const std::string& line) { return runShell(line); }
Result run(const std::string& args, const std::string& prefix = "") { return runCli(args, prefix); }

bool havePoseModels() {
  const char* m = std::getenv("ACTIONTRANSFER_POSE_MODELS");
  return m && fileExists(std::string(m) + "/blazepose-full.pb");
}

std::string shell(const std::string& cmd) { return runShell(cmd).output; }  // a helper command's output

// A GStreamer registry of this machine's plugins less some files: a machine where they are not
// installed. The variables go before the command.
std::string withoutPlugins(const std::string& dir, const std::vector<std::string>& hidden) {
  const std::string plugins = dir + "/plugins";
  fs::create_directories(plugins);
  const std::string system = shell("pkg-config --variable=pluginsdir gstreamer-1.0");
  const fs::path from = system.substr(0, system.find('\n'));
  for (const auto& e : fs::directory_iterator(from)) {
    bool hide = false;
    for (const auto& h : hidden) hide |= e.path().filename() == h;
    if (!hide && !fs::exists(plugins / e.path().filename())) fs::create_symlink(e.path(), plugins / e.path().filename());
  }
  return "GST_PLUGIN_SYSTEM_PATH_1_0=" + plugins + " GST_REGISTRY_1_0=" + dir + "/registry.bin";
}

// What a run must look like: status 1, quickly, one error line naming `file` and saying `what`.
void expectClearFailure(const Result& r, const std::string& file, const std::string& what, const std::string& context) {
  EXPECT_EQ(r.code, 1) << context << "\n" << r.output;
  EXPECT_LT(r.seconds, 60.0) << context << ": took " << r.seconds << " s\n" << r.output;
  EXPECT_NE(r.output.find("error: " + file + ": "), std::string::npos) << context << ": the file is not named\n" << r.output;
  EXPECT_NE(r.output.find(what), std::string::npos) << context << ": wanted '" << what << "'\n" << r.output;
  EXPECT_EQ(r.output.find("terminate called"), std::string::npos) << context << "\n" << r.output;
}

void expectNothingLeft(const std::string& dir, const std::string& name, const std::string& context) {
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    EXPECT_TRUE(f.find(name) == std::string::npos) << context << ": left " << e.path();
  }
}

class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = writeTemp("bad", "") + ".d";
    fs::create_directories(dir_);
    const std::string sports = dataDir() + "/video/sports2d/demo.mp4";
    if (fileExists(sports)) {  // the first 200 kB of a real clip
      const std::string whole = readText(sports);
      std::ofstream(dir_ + "/truncated.mp4", std::ios::binary) << whole.substr(0, 200000);
    }
    std::ofstream(dir_ + "/empty.mp4");
    std::ofstream(dir_ + "/notes.mp4") << "these are my notes, not a video\n";
    shell("gst-launch-1.0 -q audiotestsrc num-buffers=40 ! audioconvert ! vorbisenc ! webmmux ! filesink location=" + dir_ +
          "/audio.webm");
    std::ofstream(dir_ + "/afile");  // a file where a folder should be
    if (havePoseModels())
      shell(std::string(ACTIONTRANSFER_EXE) + " target " + dataDir() + "/images/coco_skier/000000000785.jpg --atlas 64 --no-shape -o " +
            dir_ + "/skier.target");
  }
  void SetUp() override {
    if (!havePoseModels()) GTEST_SKIP() << "no pose models";
    if (!fileExists(dir_ + "/skier.target/profile.json")) GTEST_SKIP() << "the skier's profile was not made";
    if (!fileExists(dir_ + "/truncated.mp4")) GTEST_SKIP() << "no Sports2D clip in the data";
  }
  static std::string dir_;
  // The bad videos and what each must be called.
  static std::vector<std::pair<std::string, std::string>> badVideos() {
    return {{"truncated.mp4", "truncated or damaged"},
            {"empty.mp4", "empty"},
            {"notes.mp4", "not a video or motion file"},
            {"audio.webm", "no video stream"}};
  }
};
std::string BadInput::dir_;

}  // namespace

TEST_F(BadInput, TransferNamesTheVideoAndWritesNothing) {
  for (const auto& [name, what] : badVideos()) {
    const std::string video = dir_ + "/" + name;
    const Result r = run("transfer --target " + dir_ + "/skier.target --motion " + video + " -o " + dir_ + "/out_" + name + ".mp4");
    expectClearFailure(r, video, what, "transfer " + name);
  }
  expectNothingLeft(dir_, "out_", "transfer");
}

TEST_F(BadInput, EvalNamesTheVideo) {
  const std::string p2s = dataDir() + "/multiview/pose2sim_single";
  if (!fileExists(p2s + "/calibration/Calib_cams01-03.toml")) GTEST_SKIP() << "no Pose2Sim data";
  const std::string reenact = "eval --target " + dir_ + "/skier.target --motion " + p2s +
                              "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc --calibration " + p2s +
                              "/calibration/Calib_cams01-03.toml --camera cam03 --frames 1-2";
  for (const auto& [name, what] : badVideos()) {
    const std::string video = dir_ + "/" + name;
    expectClearFailure(run(reenact + " --video " + video), video, what, "eval " + name);
  }
  // Frames cannot be saved under a file; results cannot go to a full disk.
  const std::string real = p2s + "/videos/cam03.mp4";
  expectClearFailure(run(reenact + " --video " + real + " --save-frames " + dir_ + "/afile/frames"), dir_ + "/afile/frames",
                     "cannot write", "eval --save-frames under a file");
  const Result full = runLine("(" + std::string(ACTIONTRANSFER_EXE) + " " + reenact + " --video " + real + " >/dev/full)");
  EXPECT_EQ(full.code, 1) << full.output;
  EXPECT_NE(full.output.find("cannot write the results to standard output"), std::string::npos) << full.output;
}

TEST_F(BadInput, TargetNamesThePhotoOrVideo) {
  // A target video that is not one: the same words as for a motion video.
  for (const auto& [name, what] : badVideos()) {
    const std::string video = dir_ + "/" + name;
    const Result r = run("target " + video + " -o " + dir_ + "/t_" + name + ".target");
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_LT(r.seconds, 60.0) << r.output;
    EXPECT_NE(r.output.find(video + ": "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(name == "empty.mp4" ? "empty file" : what), std::string::npos) << r.output;
  }
  // A photo that is not one.
  std::ofstream(dir_ + "/notes.jpg") << "these are my notes, not a photo\n";
  const Result r = run("target " + dir_ + "/notes.jpg -o " + dir_ + "/t_notes.target");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find(dir_ + "/notes.jpg: not an image"), std::string::npos) << r.output;
  expectNothingLeft(dir_, "t_", "target");
  // Outputs that cannot be written are refused before the work.
  const std::string skier = dataDir() + "/images/coco_skier/000000000785.jpg";
  expectClearFailure(run("target " + skier + " --atlas 64 -o " + dir_ + "/afile/x.target"), dir_ + "/afile/x.target",
                     "cannot write here", "target under a file");
  expectClearFailure(run("target " + skier + " --atlas 64 -o /dev/full"), "/dev/full", "not a folder", "target to /dev/full");
  // A plate photo that is not one is refused before the work; one of another place after the fit,
  // naming it, and nothing is written.
  const auto refused = [&](const Result& plated, const std::string& file, const std::string& what) {
    EXPECT_EQ(plated.code, 1) << plated.output;
    EXPECT_LT(plated.seconds, 60.0) << plated.output;
    EXPECT_NE(plated.output.find(file + ": " + what), std::string::npos) << plated.output;
  };
  const Result notAPlate = run("target " + skier + " --atlas 64 --plate " + dir_ + "/notes.jpg -o " + dir_ + "/t_plate.target");
  refused(notAPlate, dir_ + "/notes.jpg", "not an image");
  EXPECT_LT(notAPlate.seconds, 5.0) << "before the work";
  if (havePoseModels()) {
    const std::string elsewhere = dataDir() + "/multiview/pose2sim_single/videos/cam01.mp4";
    const std::string frame = dir_ + "/lab.png";
    ASSERT_EQ(runLine("gst-launch-1.0 -q filesrc location=" + elsewhere +
                      " ! decodebin ! videoconvert ! videoscale ! video/x-raw,width=540,height=960 ! pngenc snapshot=true ! filesink location=" + frame)
                  .code,
              0);
    refused(run("target " + skier + " --atlas 64 --no-shape --no-clothing --plate " + frame + " -o " + dir_ + "/t_plate.target"), frame,
            "not the photo's scene without the person");
    expectNothingLeft(dir_, "t_plate", "target with a plate of another place");
  }
  // A profile that exists is replaced only by a complete one.
  const Result again = run("target " + dir_ + "/notes.mp4 -o " + dir_ + "/skier.target");
  EXPECT_EQ(again.code, 1) << again.output;
  EXPECT_TRUE(fileExists(dir_ + "/skier.target/profile.json"));
  expectNothingLeft(dir_, ".part", "target over an existing profile");
}

TEST_F(BadInput, UnwritableOutputsFailAtOnce) {
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh";
  const std::string transfer = "transfer --target " + dir_ + "/skier.target --motion " + walk;
  expectClearFailure(run(transfer + " -o " + dir_ + "/afile/walk.mp4"), dir_ + "/afile/walk.mp4", "cannot write here",
                     "transfer under a file");
  expectClearFailure(run(transfer + " -o " + dir_ + "/no/such/folder/walk.webm"), dir_ + "/no/such/folder/walk.webm",
                     "cannot write here", "transfer into a missing folder");
  expectClearFailure(run(transfer + " -o /dev/full --format mp4"), "/dev/full", "no space left", "transfer to /dev/full");
  const Result named = run(transfer + " -o /dev/full");  // no container to go by: a usage error naming it
  EXPECT_EQ(named.code, 2) << named.output;
  EXPECT_NE(named.output.find("/dev/full"), std::string::npos) << named.output;
}

TEST_F(BadInput, MissingDecoderOrElementSaysWhichPackage) {
  const std::string cam03 = dataDir() + "/multiview/pose2sim_single/videos/cam03.mp4";
  if (!fileExists(cam03)) GTEST_SKIP() << "no Pose2Sim data";
  // A machine without the FFmpeg decoders (and OpenH264): H.264 cannot be decoded.
  const std::string noLibav = withoutPlugins(dir_ + "/nolibav", {"libgstlibav.so", "libgstopenh264.so"});
  const Result r = run("transfer --target " + dir_ + "/skier.target --motion " + cam03 + " -o " + dir_ + "/nodec.mp4", noLibav);
  expectClearFailure(r, cam03, "no decoder for H.264", "transfer without libav");
  EXPECT_NE(r.output.find("install gstreamer1.0-libav"), std::string::npos) << r.output;
  expectNothingLeft(dir_, "nodec", "transfer without libav");
  const std::string p2s = dataDir() + "/multiview/pose2sim_single";
  const Result e = run("eval --target " + dir_ + "/skier.target --motion " + p2s +
                           "/trc/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc --calibration " + p2s +
                           "/calibration/Calib_cams01-03.toml --camera cam03 --frames 1-2 --video " + cam03,
                       noLibav);
  expectClearFailure(e, cam03, "no decoder for H.264", "eval without libav");
  // A machine without gstreamer1.0-plugins-bad: no h264parse for the MP4 output.
  const std::string noBad = withoutPlugins(dir_ + "/nobad", {"libgstvideoparsersbad.so"});
  const Result p = run("transfer --target " + dir_ + "/skier.target --motion " + dataDir() + "/mocap/cmu/02_01.bvh -o " + dir_ +
                           "/noparse.mp4",
                       noBad);
  EXPECT_EQ(p.code, 1) << p.output;
  EXPECT_NE(p.output.find("h264parse is not installed: install gstreamer1.0-plugins-bad"), std::string::npos) << p.output;
  expectNothingLeft(dir_, "noparse", "transfer without plugins-bad");
}

TEST_F(BadInput, ProgressIsOneLinePerTenthInALog) {
  // stderr is a pipe here: whole lines, no carriage returns; the last says 100%.
  const Result r = run("transfer --target " + dir_ + "/skier.target --motion " + dataDir() + "/mocap/cmu/02_01.bvh --size 64x48 -o " +
                       dir_ + "/walk.webm");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find('\r'), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("100%"), std::string::npos) << r.output;
  int lines = 0;
  for (char c : r.output) lines += c == '\n';
  EXPECT_LE(lines, 14) << r.output;  // at most one a tenth, the result and a warning or two
  EXPECT_TRUE(fileExists(dir_ + "/walk.webm"));
  expectNothingLeft(dir_, "walk.webm.part", "a good run");
  // On a terminal (script(1) gives one) the line rewrites itself: "\r" and clear to its end.
  const Result tty = runLine("script -q -e -c '" + std::string(ACTIONTRANSFER_EXE) + " transfer --target " + dir_ +
                             "/skier.target --motion " + dataDir() + "/mocap/cmu/02_01.bvh --size 64x48 -o " + dir_ +
                             "/walk2.webm' /dev/null </dev/null");  // a closed stdin would lose script's output
  if (tty.output.find("script: ") == 0) GTEST_SKIP() << "no script(1): " << tty.output;
  EXPECT_EQ(tty.code, 0) << tty.output;
  EXPECT_NE(tty.output.find("\r"), std::string::npos) << tty.output;
  EXPECT_NE(tty.output.find("\033[K"), std::string::npos) << tty.output;
}

namespace {

// The file's digest; a missing file fails the test (and digests to nothing alike).
std::string md5(const std::string& file) {
  EXPECT_TRUE(fileExists(file)) << file;
  return fileExists(file) ? shell("md5sum < '" + file + "'") : "missing " + file;
}

// A run refused before any work because its output is one of its inputs: status 1, quickly, the
// error naming the output and the input, the input unchanged byte for byte.
void expectRefusedOverInput(const std::string& args, const std::string& output, const std::string& input) {
  const std::string before = md5(input);
  const Result r = run(args);
  EXPECT_EQ(r.code, 1) << args << "\n" << r.output;
  EXPECT_LT(r.seconds, 60.0) << args << ": took " << r.seconds << " s";
  EXPECT_NE(r.output.find("error: " + output + ": is the input " + input + ";"), std::string::npos) << args << "\n" << r.output;
  EXPECT_EQ(md5(input), before) << args << ": the input changed";
  EXPECT_EQ(r.output.find("terminate called"), std::string::npos) << r.output;
}

// Runs the tool with `args` in the background until `part` (its output's temporary name) exists,
// then kills it with SIGKILL; true when the run was under way and killed, not finished.
bool killedUnderWay(const std::string& args, const std::string& part) {
  const Result r = runLine("(" + std::string(ACTIONTRANSFER_EXE) + " " + args + " >/dev/null 2>&1 & pid=$!; " +
                           "while kill -0 $pid 2>/dev/null && [ ! -e '" + part + "' ]; do sleep 0.01; done; " +
                           "kill -9 $pid 2>/dev/null; wait $pid; echo status=$?)");
  return r.output.find("status=137") != std::string::npos;
}

}  // namespace

// `-o` naming an input (the same path, another path to it, a link to it) is refused by every
// command that writes, before it reads or writes anything.
TEST_F(BadInput, NoCommandWritesOverItsInput) {
  const std::string d = dir_ + "/over";
  fs::create_directories(d);
  const std::string walk = d + "/my walk.bvh";
  fs::copy_file(dataDir() + "/mocap/cmu/02_01.bvh", walk, fs::copy_options::overwrite_existing);
  const std::string q = "'" + walk + "'";
  expectRefusedOverInput("retarget --motion " + q + " -o " + q, walk, walk);
  expectRefusedOverInput("retarget --motion " + q + " -o '" + d + "/../over/my walk.bvh'", d + "/../over/my walk.bvh", walk);
  const std::string link = d + "/link.bvh";
  fs::remove(link);
  fs::create_symlink(walk, link);
  expectRefusedOverInput("retarget --motion " + link + " -o " + d + "/fine.json -o " + q, walk, link);
  // Images by a link named as an image: the link's target is the input.
  const std::string sheet = d + "/sheet.png";
  fs::remove(sheet);
  fs::create_symlink(walk, sheet);
  expectRefusedOverInput("preview " + q + " -o " + sheet, sheet, walk);

  ASSERT_EQ(run("retarget --motion " + q + " -o " + d + "/walk.json").code, 0);
  const std::string json = d + "/walk.json";
  const std::string p2s = dataDir() + "/multiview/pose2sim_single";
  const std::string calibration = p2s + "/calibration/Calib_cams01-03.toml", cam01 = p2s + "/videos/cam01.mp4";
  const std::string target = dir_ + "/skier.target";
  const std::string texture = target + "/texture.png";
  expectRefusedOverInput("transfer --target " + target + " --motion " + q + " -o " + texture + " --format mp4", texture, texture);
  const std::string clip = dir_ + "/truncated.mp4";
  expectRefusedOverInput("transfer --target " + target + " --motion " + clip + " -o " + clip, clip, clip);
  const std::string photo = d + "/me.jpg";
  fs::copy_file(dataDir() + "/images/coco_skier/000000000785.jpg", photo, fs::copy_options::overwrite_existing);
  expectRefusedOverInput("target " + photo + " -o " + photo, photo, photo);
  // A profile folder is replaced whole: photos inside it would go with the old one.
  const std::string inside = d + "/me.target";
  fs::create_directories(inside);
  fs::copy_file(photo, inside + "/front.jpg", fs::copy_options::overwrite_existing);
  const Result held = run("target " + inside + "/front.jpg -o " + inside);
  EXPECT_EQ(held.code, 1) << held.output;
  EXPECT_NE(held.output.find("error: " + inside + ": holds the input " + inside + "/front.jpg;"), std::string::npos) << held.output;
  EXPECT_TRUE(fileExists(inside + "/front.jpg"));
  if (fileExists(calibration) && fileExists(cam01)) {
    expectRefusedOverInput("refine --motion " + json + " --performer " + target + " --calibration " + calibration +
                               " --view cam01=" + cam01 + " -o " + json,
                           json, json);
    expectRefusedOverInput("eval --target " + target + " --motion " + json + " --calibration " + calibration +
                               " --camera cam01 --video " + cam01 + " --frames 1-2 --per-frame " + json,
                           json, json);
  }
  const std::string picture = d + "/people.png";
  fs::remove(picture);
  fs::create_symlink(clip, picture);
  expectRefusedOverInput("track " + clip + " --picture " + picture, picture, clip);
  const std::string jobs = d + "/jobs.csv";
  std::ofstream(jobs) << "target,motion,output\n" << target << "," << json << "," << d << "/job.webm\n";
  expectRefusedOverInput("batch " + jobs + " --summary " + jobs, jobs, jobs);
  expectRefusedOverInput("batch " + jobs + " --summary " + json, json, json);
  expectRefusedOverInput("live --target " + target + " --file " + clip + " --report " + clip + " -o " + d + "/live.mkv", clip, clip);
  expectRefusedOverInput("live --target " + target + " --file " + clip + " -o " + clip, clip, clip);
  const std::string poses = d + "/poses.json";
  std::ofstream(poses) << "{\"frames\": [{\"rotations\": [], \"translation\": [0, 0, 0]}]}\n";
  expectRefusedOverInput("model export --pose " + poses + " -o " + poses, poses, poses);
}

// Outputs that are not files in a folder are written as they are: a named pipe to its reader,
// /dev/stdout to wherever it leads.
TEST_F(BadInput, PipesAndStandardOutputAreWrittenDirectly) {
  const std::string d = dir_ + "/direct";
  fs::create_directories(d);
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh";
  const std::string pipe = d + "/walk.json";
  ASSERT_EQ(runLine("rm -f " + pipe + " && mkfifo " + pipe).code, 0);
  const Result r = runLine("timeout 60 cat " + pipe + " > " + d + "/got.json & timeout 60 " + std::string(ACTIONTRANSFER_EXE) +
                           " retarget --motion " + walk + " -o " + pipe + "; wait");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(readText(d + "/got.json").find("\"frames\""), std::string::npos) << r.output;
  EXPECT_FALSE(fileExists(d + "/.walk.json.part"));
  const Result o = runLine(std::string(ACTIONTRANSFER_EXE) + " model export -o /dev/stdout > " + d + "/body.obj");
  EXPECT_EQ(o.code, 0) << o.output;
  EXPECT_NE(readText(d + "/body.obj").find("\nv "), std::string::npos);
  // A usage error after the output was opened leaves no temporary name.
  const Result u = run("retarget --motion " + walk + " -o " + d + "/w.json --smoothing 2");
  EXPECT_EQ(u.code, 2) << u.output;
  EXPECT_FALSE(fileExists(d + "/.w.json.part"));
}

// A run killed half way leaves the output it would replace as it was: it writes under a
// temporary name until it is complete. The inputs here are named pipes that nobody writes, so
// each run is held under way, deterministically, until it is killed.
TEST_F(BadInput, AKilledRunLeavesTheOldOutputIntact) {
  const std::string d = dir_ + "/killed";
  fs::create_directories(d);
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh";
  const std::string old = d + "/walk.json";
  ASSERT_EQ(run("retarget --motion " + walk + " -o " + old).code, 0);
  const std::string before = md5(old);
  const std::string pipe = d + "/held.bvh";
  ASSERT_EQ(runLine("rm -f " + pipe + " && mkfifo " + pipe).code, 0);
  EXPECT_TRUE(killedUnderWay("retarget --motion " + pipe + " -o " + old, d + "/.walk.json.part"));
  EXPECT_EQ(md5(old), before) << "retarget";
  // The next run replaces it, the stale temporary name no obstacle.
  ASSERT_EQ(run("retarget --motion " + walk + " --smoothing 0.5 -o " + old).code, 0);
  EXPECT_NE(md5(old), before);
  EXPECT_FALSE(fileExists(d + "/.walk.json.part"));

  const std::string video = d + "/walk.webm";
  ASSERT_EQ(run("transfer --target " + dir_ + "/skier.target --motion " + walk + " --size 64x48 -o " + video).code, 0);
  const std::string rendered = md5(video);
  const std::string heldVideo = d + "/held.mp4";
  ASSERT_EQ(runLine("rm -f " + heldVideo + " && mkfifo " + heldVideo).code, 0);
  EXPECT_TRUE(killedUnderWay("transfer --target " + dir_ + "/skier.target --motion " + heldVideo + " --size 64x48 -o " + video,
                             d + "/.walk.webm.part"));
  EXPECT_EQ(md5(video), rendered) << "transfer";
  // PNG frames: the earlier run's stay as they are until the new run's are all written.
  const std::string frames = d + "/f%04d.png";
  ASSERT_EQ(run("transfer --target " + dir_ + "/skier.target --motion " + walk + " --size 64x48 -o " + frames).code, 0);
  const std::string first = md5(d + "/f0000.png");
  ASSERT_TRUE(fileExists(d + "/f0085.png"));
  EXPECT_TRUE(killedUnderWay("transfer --target " + dir_ + "/skier.target --motion " + heldVideo + " --size 64x48 -o " + frames,
                             d + "/.f_04d.png.part"));
  EXPECT_EQ(md5(d + "/f0000.png"), first) << "transfer to PNG frames";
  EXPECT_TRUE(fileExists(d + "/f0085.png"));
  // A complete run of fewer frames leaves only its own.
  ASSERT_EQ(run("transfer --target " + dir_ + "/skier.target --motion " + walk + " --fps 10 --size 64x48 -o " + frames).code, 0);
  EXPECT_TRUE(fileExists(d + "/f0020.png"));
  EXPECT_FALSE(fileExists(d + "/f0085.png"));
  EXPECT_FALSE(fs::exists(d + "/.f_04d.png.part"));

  // A target profile: the old folder stays whole until the new one is complete.
  const std::string profile = dir_ + "/skier.target/profile.json";
  const std::string copy = d + "/skier.target";
  fs::remove_all(copy);
  fs::copy(dir_ + "/skier.target", copy);
  const std::string profileBefore = md5(copy + "/profile.json");
  const std::string clip = dataDir() + "/multiview/pose2sim_single/videos/cam02.mp4";
  if (fileExists(clip)) {
    EXPECT_TRUE(killedUnderWay("target " + clip + " --atlas 64 -o " + copy, d + "/.skier.target.part"));
    EXPECT_EQ(md5(copy + "/profile.json"), profileBefore) << "target";
    EXPECT_TRUE(fileExists(copy + "/texture.png"));
  }
}

// OpenCV's and GStreamer's own log lines stay out of a user's way; the tool names the problem.
TEST_F(BadInput, OnlyTheToolSpeaks) {
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh";
  const std::string missing = dir_ + "/notexture.target", garbled = dir_ + "/garbled.target";
  for (const std::string& t : {missing, garbled}) {
    fs::remove_all(t);
    fs::copy(dir_ + "/skier.target", t);
    fs::remove(t + "/texture.png");
  }
  // A PNG cut short: libpng has its own say about it, past OpenCV's log.
  std::ofstream(garbled + "/texture.png", std::ios::binary) << readText(dir_ + "/skier.target/texture.png").substr(0, 300);
  for (const auto& [target, what] : {std::pair<std::string, std::string>{missing, "no such file"}, {garbled, "not an image"}}) {
    for (const std::string& args : {"transfer --target " + target + " --motion " + walk + " -o " + dir_ + "/nt.webm",
                                    "eval --target " + target}) {
      const Result r = run(args);
      EXPECT_EQ(r.code, 1) << args << "\n" << r.output;
      EXPECT_NE(r.output.find(target + "/texture.png: " + what), std::string::npos) << args << "\n" << r.output;
      // Every line is the tool's own: no "[ WARN:0@0.1] global ... imread_(...)".
      std::istringstream lines(r.output);
      for (std::string line; std::getline(lines, line);)
        if (!line.empty()) {
          EXPECT_EQ(line.rfind("actiontransfer: ", 0), 0u) << args << ": '" << line << "'";
        }
    }
  }
  // --verbose lets the library's own line through as well.
  const Result v = run("--verbose eval --target " + garbled);
  EXPECT_EQ(v.code, 1) << v.output;
  EXPECT_NE(v.output.find("libpng error"), std::string::npos) << v.output;
  EXPECT_NE(v.output.find(garbled + "/texture.png: not an image"), std::string::npos) << v.output;
}
