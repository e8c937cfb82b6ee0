// actiontransfer batch: a list of transfer jobs run N at a time, each as its own `transfer`
// process (one crashing job cannot take the others down), skipping outputs that exist (every
// output is written under a temporary name and renamed when complete, so one that exists is
// finished), with a summary. --shard I/N takes every N-th job so that a cluster scheduler's job
// array (Slurm, a Kubernetes Indexed Job) shares one list out.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "batch_jobs.h"
#include "cli.h"
#include "common/error.h"

extern char** environ;

namespace {

const char* kBatchUsage =
    "Usage: actiontransfer batch JOBS [-j N] [--shard I/N] [--summary FILE]\n"
    "\n"
    "Runs a list of transfers. JOBS is a CSV file whose header names the columns target, motion,\n"
    "output and, optionally, options (more `transfer` options, as on a command line: \"--size\n"
    "640x360 --fps 25\"), or a JSON array of objects with those keys (options: a string or a list\n"
    "of strings). Relative paths are relative to the folder of JOBS. Each job is a `transfer`\n"
    "process of its own; a job whose output exists is skipped (outputs are renamed into place only\n"
    "when complete, so a list can be run again after a crash and goes on where it stopped). A bad\n"
    "row, a missing target or motion, two jobs writing one output: that job fails with the reason,\n"
    "the others run. Prints a summary (done, skipped, failed with the reason, seconds); exits 1\n"
    "when a job failed.\n"
    "\n"
    "Options:\n"
    "  -j N               jobs at a time on this machine (default 1; each transfer uses a few threads)\n"
    "  --shard I/N        only jobs I, I+N, I+2N, ... (counting rows from 0): shard I of N\n"
    "  --summary FILE     also write the summary as JSON (written whole, or not at all)\n"
    "\n"
    "Cluster job arrays (examples/batch/):\n"
    "  Slurm:       sbatch --array=0-3 examples/batch/slurm.sbatch jobs.csv\n"
    "               (each task: --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)\n"
    "  Kubernetes:  an Indexed Job with completions N (each pod: --shard $JOB_COMPLETION_INDEX/N)\n";

// What makes a job unrunnable before it is run: missing fields or files, options that belong to
// the job list, two jobs writing one file.
void checkJobs(std::vector<BatchJob>& jobs, const std::filesystem::path& base) {
  namespace fs = std::filesystem;
  std::map<std::string, int> writers;
  for (BatchJob& j : jobs) {
    auto resolve = [&](std::string& p) {
      if (!p.empty() && fs::path(p).is_relative()) p = (base / p).lexically_normal().string();
    };
    resolve(j.target), resolve(j.motion), resolve(j.output);
    if (!j.problem.empty()) continue;
    if (j.target.empty() || j.motion.empty() || j.output.empty()) {
      j.problem = std::string("no ") + (j.target.empty() ? "target" : j.motion.empty() ? "motion" : "output");
    } else if (!fs::is_directory(j.target)) {
      j.problem = "target " + j.target + ": no such profile folder";
    } else if (!fs::exists(j.motion)) {
      j.problem = "motion " + j.motion + ": no such file";
    } else {
      for (const std::string& o : j.options)
        if (o == "--target" || o == "--motion" || o == "-o" || o == "--output" || o.rfind("--target=", 0) == 0 ||
            o.rfind("--motion=", 0) == 0 || o.rfind("--output=", 0) == 0)
          j.problem = "options: " + o + " belongs in its own column";
    }
    if (!j.problem.empty()) continue;
    const std::string key = fs::weakly_canonical(j.output).string();
    if (writers.count(key)) j.problem = "writes " + j.output + ", as row " + std::to_string(writers[key]) + " does";
    else writers[key] = j.row;
  }
}

std::string trimmed(const std::string& s) {
  const auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// The last thing a failed transfer said (its error line), from its captured output.
std::string lastError(const std::string& log) {
  std::ifstream in(log);
  std::string line, last, error;
  while (std::getline(in, line)) {
    for (char& c : line)
      if (c == '\r') c = '\n';
    const auto cut = line.find_last_of('\n');
    if (cut != std::string::npos) line = line.substr(cut + 1);
    if (trimmed(line).empty()) continue;
    last = line;
    if (line.rfind("actiontransfer:", 0) == 0) error = line;
  }
  const std::string& s = error.empty() ? last : error;
  return s.rfind("actiontransfer: ", 0) == 0 ? s.substr(16) : s;
}

volatile sig_atomic_t stopRequested = 0;
void requestStop(int) { stopRequested = 1; }

struct Running {
  BatchJob* job;
  std::string log;
  std::chrono::steady_clock::time_point start;
};

pid_t spawnTransfer(const BatchJob& j, const std::string& log) {
  std::vector<std::string> args = {"actiontransfer", "transfer", "--target", j.target, "--motion", j.motion, "-o", j.output};
  args.insert(args.end(), j.options.begin(), j.options.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

void writeSummary(const std::string& path, const std::vector<BatchJob*>& jobs, const std::vector<std::string>& inputs) {
  nlohmann::json doc = nlohmann::json::array();
  for (const BatchJob* j : jobs)
    doc.push_back({{"row", j->row}, {"line", j->line}, {"target", j->target}, {"motion", j->motion}, {"output", j->output},
                   {"status", j->status}, {"reason", j->reason}, {"seconds", j->seconds}});
  OutputFile out(path, inputs);
  std::ofstream f(out.writePath());
  f << doc.dump(1) << "\n";
  f.close();
  if (!f) throw PipelineFailure(path + ": cannot write");
  out.commit();
}

}  // namespace

int cmdBatch(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2, {"-j", "--shard", "--summary"}, {}, kBatchUsage, true);
  if (a.positional.size() != 1) usageError("batch takes one job list", kBatchUsage);
  const std::string list = a.positional[0];
  int parallel = 1;
  if (a.flag("-j")) {
    char* end = nullptr;
    parallel = static_cast<int>(std::strtol(a.get("-j").c_str(), &end, 10));
    if (!end || *end || parallel < 1 || parallel > 256) usageError("-j: 1..256 jobs at a time", kBatchUsage);
  }
  int shard = 0, shards = 1;
  if (a.flag("--shard")) {
    char slash = 0, extra = 0;
    if (std::sscanf(a.get("--shard").c_str(), "%d%c%d%c", &shard, &slash, &shards, &extra) != 3 || slash != '/' ||
        shards < 1 || shard < 0 || shard >= shards)
      usageError("--shard wants I/N with 0 <= I < N (got '" + a.get("--shard") + "')", kBatchUsage);
  }
  std::ifstream in(list, std::ios::binary);
  if (!in) throw std::runtime_error(list + ": cannot read the job list");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  std::vector<BatchJob> jobs = parseJobList(list, text);
  if (jobs.empty()) throw at::InputError(list, 0, "no jobs in the list");
  checkJobs(jobs, std::filesystem::absolute(list).parent_path());
  // The summary is never the list, nor a job's input or output; said now, before any job runs.
  std::vector<std::string> summaryInputs = {list};
  for (const BatchJob& j : jobs) summaryInputs.insert(summaryInputs.end(), {j.motion, j.output});
  if (a.flag("--summary")) refuseOutputOverInputs(a.get("--summary"), summaryInputs);

  std::vector<BatchJob*> mine;
  for (BatchJob& j : jobs)
    if (j.row % shards == shard) mine.push_back(&j);
  std::printf("batch %s: %zu jobs, shard %d/%d takes %zu, %d at a time\n", list.c_str(), jobs.size(), shard, shards,
              mine.size(), parallel);
  std::fflush(stdout);

  struct sigaction stop {};
  stop.sa_handler = requestStop;
  sigaction(SIGTERM, &stop, nullptr);
  sigaction(SIGINT, &stop, nullptr);
  std::map<pid_t, Running> running;
  std::size_t next = 0;
  bool childrenStopped = false;
  char logDir[] = "/tmp/actiontransfer-batch-XXXXXX";
  if (!mkdtemp(logDir)) throw std::runtime_error(std::string("cannot make a folder for the jobs' logs: ") + std::strerror(errno));
  auto report = [](const BatchJob& j) {
    std::printf("row %d  %-7s %6.1f s  %s%s%s\n", j.row, j.status.c_str(), j.seconds, j.output.c_str(),
                j.reason.empty() ? "" : "  ", j.reason.c_str());
    std::fflush(stdout);
  };
  while (next < mine.size() || !running.empty()) {
    while (!stopRequested && next < mine.size() && static_cast<int>(running.size()) < parallel) {
      BatchJob& j = *mine[next++];
      if (!j.problem.empty()) {
        j.status = "failed", j.reason = list + ":" + std::to_string(j.line) + ": " + j.problem;
        report(j);
      } else if (std::filesystem::exists(j.output)) {
        j.status = "skipped", j.reason = "the output exists";
        report(j);
      } else {
        std::error_code ec;  // the output's folder is made, as a render farm's output tree would be
        std::filesystem::create_directories(std::filesystem::path(j.output).parent_path(), ec);
        const std::string log = std::string(logDir) + "/row" + std::to_string(j.row) + ".log";
        const pid_t pid = spawnTransfer(j, log);
        if (pid < 0) {
          j.status = "failed", j.reason = std::string("cannot start transfer: ") + std::strerror(errno);
          report(j);
        } else {
          running[pid] = {&j, log, std::chrono::steady_clock::now()};
        }
      }
    }
    if (running.empty()) break;
    if (stopRequested && !childrenStopped) {  // the scheduler's SIGTERM (scancel, a pod deleted): pass it on
      for (const auto& [child, r] : running) kill(child, SIGTERM);
      childrenStopped = true;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    BatchJob& j = *it->second.job;
    j.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.start).count();
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      j.status = "done";
    } else {
      j.status = "failed";
      j.reason = WIFSIGNALED(status) ? std::string("killed by signal ") + std::to_string(WTERMSIG(status))
                                     : lastError(it->second.log);
      if (j.reason.empty()) j.reason = "transfer exited with " + std::to_string(WEXITSTATUS(status));
    }
    std::remove(it->second.log.c_str());
    running.erase(it);
    report(j);
  }
  rmdir(logDir);
  int done = 0, skipped = 0, failed = 0, unrun = 0;
  for (BatchJob* j : mine) {
    if (j->status == "pending") j->status = "not run", j->reason = "the batch was stopped";
    done += j->status == "done", skipped += j->status == "skipped", failed += j->status == "failed", unrun += j->status == "not run";
  }
  std::printf("summary: %d done, %d skipped, %d failed, %d not run\n", done, skipped, failed, unrun);
  for (BatchJob* j : mine)
    if (j->status == "failed") std::printf("  failed: row %d (%s): %s\n", j->row, j->output.c_str(), j->reason.c_str());
  if (a.flag("--summary")) writeSummary(a.get("--summary"), mine, summaryInputs);
  return failed || unrun ? 1 : 0;
}

const char* batchUsage() { return kBatchUsage; }
