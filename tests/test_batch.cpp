// actiontransfer batch as an operator uses it: a job list shared out by shards (run as local
// processes through examples/batch/run-shard.sh, the way a Slurm array and a Kubernetes Indexed
// Job call it), every job run once, finished outputs skipped on a second run, bad rows failing
// alone with their reasons, and a stopped batch leaving no output that looks finished.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "cli_run.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace {

const std::string kExamples = AT_SOURCE_DIR "/examples/batch";

// A small target profile, made once for the whole file.
class Batch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const char* models = std::getenv("ACTIONTRANSFER_POSE_MODELS");
    const std::string calibration = dataDir() + "/multiview/pose2sim_single/calibration/Calib_cams01-03.toml";
    if (!models || !fileExists(std::string(models) + "/blazepose-full.pb") || !fileExists(calibration)) return;
    dir_ = writeTemp("batch", "") + ".d";
    fs::create_directories(dir_);
    cv::VideoCapture v(dataDir() + "/multiview/pose2sim_single/videos/cam01.mp4");
    cv::Mat frame;
    if (!v.read(frame)) return;
    cv::imwrite(dir_ + "/cam01.png", frame);
    const CliResult r = runCli("target " + dir_ + "/cam01.png --calibration " + calibration + " --atlas 128 -o " + dir_ + "/man.target");
    if (r.code == 0) ready_ = true;
    else std::fprintf(stderr, "%s\n", r.output.c_str());
  }
  void SetUp() override {
    if (!ready_) GTEST_SKIP() << "no target profile (pose models or Pose2Sim data missing)";
  }
  static std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ + "/" + name) << text;
    return dir_ + "/" + name;
  }
  static nlohmann::json summary(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in) << path;
    return in ? nlohmann::json::parse(in) : nlohmann::json::array();
  }
  static int framesOf(const std::string& video) {
    cv::VideoCapture v(video);
    int n = 0;
    cv::Mat f;
    while (v.read(f)) ++n;
    return n;
  }
  static inline std::string dir_;
  static inline bool ready_ = false;
};

}  // namespace

TEST_F(Batch, ShardsShareTheListOutEveryJobRunsOnceAndASecondRunSkipsThem) {
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh", run = dataDir() + "/mocap/cmu/131_01.bvh";
  // Paths relative to the list's folder; quoted options; a comment; a bad row, a missing motion, an
  // output written twice, an option transfer refuses: each fails alone.
  const std::string list = write("jobs.csv",
                                 "# four jobs and four mistakes\n"
                                 "target,motion,output,options\n"
                                 "man.target," + walk + ",out/walk.webm,--size 48x48 --fps 5\n" +
                                 "man.target," + run + ",out/run.webm,\"--size 48x48 --fps 5\"\n" +
                                 "man.target," + walk + ",out/nested/walk_inplace.webm,--size 48x48 --fps 5 --trajectory in-place\n" +
                                 "man.target," + run + ",out/run.mp4,--size 48x48 --fps 5\n" +
                                 "man.target,/no/such/motion.bvh,out/missing.webm,--size 48x48\n" +
                                 "man.target," + walk + ",out/walk.webm,--size 48x48\n" +
                                 "man.target," + walk + "\n" +
                                 "man.target," + walk + ",out/bogus.webm,--size 48x48 --bogus 1\n");
  // Two shards at once, as two array tasks would run them (Slurm's variables).
  const std::string shard = "ACTIONTRANSFER=" ACTIONTRANSFER_EXE " SUMMARY_DIR=" + dir_ + "/summaries SLURM_ARRAY_TASK_COUNT=2 ";
  // Task 0 through the sbatch file itself (as Slurm runs it, from the submit folder), task 1 through
  // the script it calls.
  const CliResult both = runShell("(" + shard + "SLURM_ARRAY_TASK_ID=0 SLURM_CPUS_PER_TASK=1 SLURM_SUBMIT_DIR=" AT_SOURCE_DIR
                                  " bash " + kExamples + "/slurm.sbatch " + list + " > " + dir_ + "/shard0.txt 2>&1 & " + shard +
                                  "SLURM_ARRAY_TASK_ID=1 " + kExamples + "/run-shard.sh " + list + " > " + dir_ +
                                  "/shard1.txt 2>&1; wait)");
  std::map<int, std::string> status, reason;
  for (int s = 0; s < 2; ++s)
    for (const auto& j : summary(dir_ + "/summaries/summary-" + std::to_string(s) + ".json")) {
      const int row = j["row"].get<int>();
      EXPECT_EQ(row % 2, s) << "row " << row << " ran in shard " << s;
      EXPECT_FALSE(status.count(row)) << "row " << row << " ran twice";
      status[row] = j["status"].get<std::string>();
      reason[row] = j["reason"].get<std::string>();
    }
  ASSERT_EQ(status.size(), 8u) << readText(dir_ + "/shard0.txt") << readText(dir_ + "/shard1.txt");
  for (int row = 0; row < 4; ++row) EXPECT_EQ(status[row], "done") << row << ": " << reason[row];
  for (int row = 4; row < 8; ++row) EXPECT_EQ(status[row], "failed") << row;
  EXPECT_NE(reason[4].find("/no/such/motion.bvh: no such file"), std::string::npos) << reason[4];
  EXPECT_NE(reason[4].find("jobs.csv:7"), std::string::npos) << reason[4];  // the file's line
  EXPECT_NE(reason[5].find("as row 0 does"), std::string::npos) << reason[5];
  EXPECT_NE(reason[6].find("2 fields where the header has 4"), std::string::npos) << reason[6];
  EXPECT_NE(reason[7].find("--bogus"), std::string::npos) << reason[7];
  EXPECT_NE(readText(dir_ + "/shard1.txt").find("failed: row 7"), std::string::npos) << readText(dir_ + "/shard1.txt");
  // The outputs are whole videos (343 CMU poses at 120/s -> 15 at 5/s), and nothing half-written is left.
  EXPECT_EQ(framesOf(dir_ + "/out/walk.webm"), 15);
  EXPECT_GT(framesOf(dir_ + "/out/run.mp4"), 5);
  EXPECT_GT(framesOf(dir_ + "/out/nested/walk_inplace.webm"), 5);
  for (const auto& e : fs::recursive_directory_iterator(dir_ + "/out"))
    EXPECT_EQ(e.path().filename().string().find(".part"), std::string::npos) << e.path();

  // Again, as one Kubernetes pod of one: the finished jobs are skipped, the bad ones fail again.
  const CliResult again = runShell("ACTIONTRANSFER=" ACTIONTRANSFER_EXE " SUMMARY_DIR=" + dir_ +
                                   "/again JOB_COMPLETION_INDEX=0 SHARDS=1 " + kExamples + "/run-shard.sh " + list);
  EXPECT_EQ(again.code, 1) << again.output;  // some jobs failed
  EXPECT_NE(again.output.find("summary: 0 done, 4 skipped, 4 failed, 0 not run"), std::string::npos) << again.output;
  EXPECT_LT(again.seconds, 60.0) << "nothing was rendered again";  // a render of the 4 jobs takes minutes
  // The Kubernetes example runs the same script, with SHARDS equal to its completions.
  const std::string job = readText(kExamples + "/indexed-job.yaml");
  EXPECT_NE(job.find("completionMode: Indexed"), std::string::npos);
  EXPECT_NE(job.find("run-shard.sh"), std::string::npos);
  const auto completions = job.find("completions: "), shards = job.find("name: SHARDS");
  ASSERT_NE(completions, std::string::npos);
  ASSERT_NE(shards, std::string::npos);
  const std::string n = job.substr(completions + 13, job.find('\n', completions) - completions - 13);
  EXPECT_NE(job.find("value: \"" + n + "\"", shards), std::string::npos) << "SHARDS must be the completions, " << n;
}

TEST_F(Batch, AJsonListWithAnOptionsListAndTheBadListsAndOptions) {
  const std::string walk = dataDir() + "/mocap/cmu/02_01.bvh";
  const std::string list = write("jobs.json", "[{\"target\": \"man.target\", \"motion\": \"" + walk +
                                                  "\", \"output\": \"json/walk.webm\", \"options\": [\"--size\", \"48x48\", \"--fps\", \"5\"]},\n"
                                                  " {\"target\": \"man.target\", \"motion\": 3, \"output\": \"json/x.webm\"},\n"
                                                  " {\"target\": \"man.target\", \"motion\": \"" + walk +
                                                  "\", \"output\": \"json/y.webm\", \"colour\": \"red\"}]");
  CliResult r = runCli("batch " + list + " -j 2 --summary " + dir_ + "/json_summary.json");
  EXPECT_EQ(r.code, 1) << r.output;
  const nlohmann::json s = summary(dir_ + "/json_summary.json");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0]["status"], "done") << s.dump();
  EXPECT_EQ(framesOf(dir_ + "/json/walk.webm"), 15);
  EXPECT_NE(s[1]["reason"].get<std::string>().find("'motion' is not a string"), std::string::npos) << s.dump();
  EXPECT_NE(s[2]["reason"].get<std::string>().find("unknown key 'colour'"), std::string::npos) << s.dump();
  // Whole-list mistakes: usage (2) or input (1) errors naming what is wrong.
  r = runCli("batch " + list + " --shard 2/2");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--shard wants I/N"), std::string::npos) << r.output;
  r = runCli("batch " + list + " -j 0");
  EXPECT_EQ(r.code, 2) << r.output;
  r = runCli("batch /no/such/jobs.csv");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("/no/such/jobs.csv"), std::string::npos) << r.output;
  r = runCli("batch " + write("noheader.csv", "target,motion\nman.target,x.bvh\n"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("noheader.csv"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("'output' column"), std::string::npos) << r.output;
  r = runCli("batch " + write("broken.json", "[{\"target\": "));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("broken.json"), std::string::npos) << r.output;
  // Without a scheduler's variables the example script says which it needs.
  r = runShell("env -u SLURM_ARRAY_TASK_ID -u JOB_COMPLETION_INDEX " + kExamples + "/run-shard.sh " + list);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("JOB_COMPLETION_INDEX"), std::string::npos) << r.output;
}

TEST_F(Batch, AStoppedBatchLeavesNoOutputThatLooksFinished) {
  const std::string list =
      write("long.csv", "target,motion,output,options\nman.target," + dataDir() + "/mocap/cmu/131_01.bvh,stopped/long.mp4,--size 320x240\n");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(ACTIONTRANSFER_EXE, "actiontransfer", "batch", list.c_str(), "--summary", (dir_ + "/stopped.json").c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Stopped while it renders (the scheduler's SIGTERM: scancel, a pod deleted).
  for (int i = 0; i < 600 && !fs::exists(dir_ + "/stopped/.long.mp4.part"); ++i)  // a busy machine starts slowly
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_FALSE(fs::exists(dir_ + "/stopped/long.mp4"));
  const nlohmann::json s = summary(dir_ + "/stopped.json");
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0]["status"], "failed") << s.dump();
  EXPECT_NE(s[0]["reason"].get<std::string>().find("signal"), std::string::npos) << s.dump();
}
