// actiontransfer live as a user runs it without a camera: a video file delivered as a camera
// delivers (in real time, each frame stamped when taken, looped) for a minute. What a live path
// must show: the source keeps its rate whatever the processing does, frames the pose model has no
// time for are dropped rather than queued (the latency stays where it started instead of growing
// by the second), memory stays flat, the pipeline reports its processing in the LATENCY query, and
// the recording plays. Then the RTP output read back by a receiver, and the sources that do not
// exist, stop or go quiet.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "cli_run.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace {

class Live : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const char* models = std::getenv("ACTIONTRANSFER_POSE_MODELS");
    const std::string calibration = dataDir() + "/multiview/pose2sim_single/calibration/Calib_cams01-03.toml";
    const std::string walk = dataDir() + "/video/sports2d/demo.mp4";
    if (!models || !fileExists(std::string(models) + "/blazepose-lite.pb") || !fileExists(calibration) ||
        !fileExists(walk))
      return;
    dir_ = writeTemp("live", "") + ".d";
    fs::create_directories(dir_);
    cv::VideoCapture v(dataDir() + "/multiview/pose2sim_single/videos/cam01.mp4");
    cv::Mat frame;
    if (!v.read(frame)) return;
    cv::imwrite(dir_ + "/cam01.png", frame);
    CliResult r = runCli("target " + dir_ + "/cam01.png --calibration " + calibration + " --atlas 128 -o " + dir_ + "/man.target");
    if (r.code != 0) {
      std::fprintf(stderr, "%s\n", r.output.c_str());
      return;
    }
    // The camera: the Sports2D walk as a webcam sends it, 640x480 Motion JPEG.
    camera_ = dir_ + "/webcam.mkv";
    r = runShell("gst-launch-1.0 -q filesrc location=" + walk +
                 " ! decodebin ! videoconvert ! videoscale add-borders=true ! "
                 "video/x-raw,width=640,height=480,pixel-aspect-ratio=1/1 ! jpegenc quality=85 ! matroskamux ! filesink location=" +
                 camera_);
    if (r.code == 0) ready_ = true;
    else std::fprintf(stderr, "%s\n", r.output.c_str());
  }
  void SetUp() override {
    if (!ready_) GTEST_SKIP() << "no target profile or camera clip (pose models or data missing)";
  }
  static nlohmann::json report(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in) << path;
    return in ? nlohmann::json::parse(in) : nlohmann::json::object();
  }
  static int framesOf(const std::string& video) {
    cv::VideoCapture v(video);
    int n = 0;
    cv::Mat f;
    while (v.read(f)) ++n;
    return n;
  }
  static std::string target() { return "--target " + dir_ + "/man.target"; }
  static inline std::string dir_, camera_;
  static inline bool ready_ = false;
};

}  // namespace

TEST_F(Live, AMinuteFromACameraKeepsItsRateDropsWhatItCannotDoAndNeitherLatencyNorMemoryGrows) {
  const std::string out = dir_ + "/live.mkv", json = dir_ + "/live.json";
  const CliResult r = runCli("live " + target() + " --file " + camera_ + " --loop --duration 60 -o " + out +
                             " --report " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json rep = report(json);
  std::printf("%s\n%s\n", r.output.substr(r.output.rfind('\n', r.output.size() - 2) + 1).c_str(), rep.dump().c_str());
  const double seconds = rep["seconds"];
  const auto taken = rep["frames"]["taken"].get<long>(), shown = rep["frames"]["shown"].get<long>();
  EXPECT_GE(seconds, 60);
  EXPECT_LT(seconds, 75) << "it stops at --duration";
  // The camera is never held back by the processing: 30 frames/s are taken all along.
  EXPECT_GT(taken, 0.9 * 30 * seconds);
  EXPECT_GE(rep["loops"].get<int>(), 1) << "the clip is shorter than a minute: it was looped";
  // Some frames were posed, fitted and rendered, every second; the rest were dropped.
  EXPECT_GE(shown, static_cast<long>(seconds / 2)) << "fewer than one frame in two seconds came out";
  EXPECT_LE(shown, taken);
  EXPECT_LE(rep["frames"]["rendered"].get<long>(), rep["frames"]["posed"].get<long>() + 1)
      << "a pose after dropped frames is drawn once, not again for each frame it missed";
  // Dropped, not queued: had the frames waited, the latency would grow by about a second every
  // second. It stays where the first ten seconds had it.
  const auto& windows = rep["latency_windows"];
  ASSERT_GE(windows.size(), 6u);
  const double early = windows[1]["median_ms"], late = windows[windows.size() - 1]["median_ms"];
  EXPECT_LT(late, 2 * early + 500) << "latency built up: " << early << " ms at 10 s, " << late << " ms at the end";
  EXPECT_LT(rep["latency_ms"]["p95"].get<double>(), 5000);
  // The elements report their processing time in the LATENCY query.
  EXPECT_GT(rep["latency_ms"]["reported_min"].get<double>(), 20);
  // Memory: flat after the first ten seconds (models loaded, buffers pooled).
  double at10 = 0, last = 0;
  for (const auto& m : rep["memory"]) {
    if (m["s"].get<double>() <= 10) at10 = m["rss_mib"];
    last = m["rss_mib"];
  }
  EXPECT_GT(at10, 0);
  EXPECT_LT(last - at10, 30) << "resident memory grew from " << at10 << " to " << last << " MiB";
  // The recording is a finished file with the frames shown.
  EXPECT_FALSE(fileExists(dir_ + "/.live.mkv.part"));
  const int frames = framesOf(out);
  EXPECT_GE(frames, shown - 2);
  EXPECT_LE(frames, shown);
  cv::VideoCapture v(out);
  cv::Mat frame;
  for (int i = 0; i < frames / 2; ++i) v.read(frame);  // one from the middle
  ASSERT_TRUE(v.read(frame));
  std::system("mkdir -p test-output");  // kept in the build folder to look at
  cv::imwrite("test-output/live_frame.png", frame);
}

TEST_F(Live, TheRtpStreamReachesAReceiver) {
  const std::string received = dir_ + "/received.mkv";
  const int port = 15000 + static_cast<int>(getpid() % 1000);
  // The receiver first, ended by SIGINT with -e so that its file is finished.
  // It is stopped once the sender is done, however long that took; 120 s is the last resort.
  const std::string pidFile = dir_ + "/receiver.pid";
  const std::string receiver = "timeout -s INT 120 gst-launch-1.0 -e -q udpsrc port=" + std::to_string(port) +
                               " caps=application/x-rtp,media=video,encoding-name=H264,clock-rate=90000 ! rtph264depay ! "
                               "h264parse ! matroskamux ! filesink location=" + received + " > /dev/null 2>&1 & echo $! > " + pidFile;
  ASSERT_EQ(std::system(receiver.c_str()), 0);
  const CliResult r = runCli("live " + target() + " --file " + camera_ + " --duration 12 --udp 127.0.0.1:" + std::to_string(port));
  std::system(("p=$(cat " + pidFile + "); kill -INT $p; for i in $(seq 200); do kill -0 $p 2>/dev/null || break; sleep 0.1; done").c_str());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_GT(framesOf(received), 3) << "the receiver decoded too few frames";
}

TEST_F(Live, SourcesThatDoNotExistStopOrGoQuietAreErrorsThatNameThem) {
  CliResult r = runCli("live " + target() + " --device /dev/video97 -o " + dir_ + "/x.mkv");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/video97: no such camera"), std::string::npos) << r.output;
  EXPECT_FALSE(fileExists(dir_ + "/x.mkv"));

  r = runCli("live " + target() + " --file " + dir_ + "/nothing.mp4 -o " + dir_ + "/x.mkv");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("nothing.mp4: no such file"), std::string::npos) << r.output;

  std::ofstream(dir_ + "/notes.mp4") << "not a video\n";
  r = runCli("live " + target() + " --file " + dir_ + "/notes.mp4 -o " + dir_ + "/x.mkv");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("notes.mp4"), std::string::npos) << r.output;
  EXPECT_FALSE(fileExists(dir_ + "/x.mkv"));

  // A live source that ends: an error, the frames it gave kept in a finished file.
  r = runCli("live " + target() + " --source \"videotestsrc is-live=true num-buffers=20 pattern=ball\" -o " + dir_ + "/ended.mkv");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("the live source stopped after 2"), std::string::npos) << r.output;  // 20 and what videorate adds
  EXPECT_TRUE(fileExists(dir_ + "/ended.mkv")) << "what it recorded is kept";
  EXPECT_NE(r.output.find("videotestsrc"), std::string::npos) << r.output;

  // A source that sends nothing.
  r = runCli("live " + target() + " --source \"videotestsrc is-live=true ! valve drop=true\" -o " + dir_ + "/quiet.mkv",
             "ACTIONTRANSFER_STALL_SECONDS=3");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("no frame for 3 s"), std::string::npos) << r.output;
  EXPECT_LT(r.seconds, 30);

  // An element that is not there is named with its package.
  r = runCli("live " + target() + " --source \"nosuchcamerasrc\" -o " + dir_ + "/x.mkv");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("nosuchcamerasrc"), std::string::npos) << r.output;
}

TEST_F(Live, UsageMistakesAreRefusedBeforeAnythingRuns) {
  const struct {
    std::string args, says;
  } cases[] = {
      {"--file a.mkv -o x.mkv", "live needs --target"},
      {"--loop --device /dev/video0 -o x.mkv", "--loop is for --file"},
      {"--file a.mkv --device /dev/video0 -o x.mkv", "one source"},
      {"--file a.mkv -o x.avi", "name it .mkv, .mp4 or .webm"},
      {"--file a.mkv -o x.mkv --udp 1.2.3.4:5", "one output"},
      {"--file a.mkv --udp nowhere", "--udp wants HOST:PORT"},
      {"--file a.mkv -o x.mkv --size 640", "--size wants WxH"},
      {"--file a.mkv -o x.mkv --duration -3", "--duration"},
      {"--file a.mkv -o x.mkv --pose-model huge", "--pose-model"},
      {"--file a.mkv -o x.mkv --person 1,", "--person"},
  };
  for (const auto& c : cases) {
    const bool needsTarget = c.args.find("--target") == std::string::npos && c.says != "live needs --target";
    const CliResult r = runCli("live " + (needsTarget ? target() + " " : "") + c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << c.args << "\n" << r.output;
  }
  // No display and no output: asked for one.
  const CliResult r = runCli("live " + target() + " --file a.mkv", "env -u DISPLAY -u WAYLAND_DISPLAY");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("no display"), std::string::npos) << r.output;
}
