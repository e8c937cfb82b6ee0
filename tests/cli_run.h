// Running the command-line tool (ACTIONTRANSFER_EXE) from tests as a user does: through the shell,
// stderr with stdout, timed.
#pragma once

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <string>

struct CliResult {
  int code;            // the exit status, -1 when killed
  std::string output;  // stdout and stderr (unless the line redirects them)
  double seconds;
};

inline CliResult runShell(const std::string& line) {
  const auto start = std::chrono::steady_clock::now();
  FILE* p = popen((line + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out,
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
}

// The tool with `args`; `prefix` goes before it (environment variables).
inline CliResult runCli(const std::string& args, const std::string& prefix = "") {
  return runShell(prefix + " " + ACTIONTRANSFER_EXE + " " + args);
}
