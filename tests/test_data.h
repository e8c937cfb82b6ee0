// Where the shared test data is: $ACTIONTRANSFER_DATA (meson test sets it from -Ddata_dir).
#pragma once

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <chrono>
#include <string>

#include <gtest/gtest.h>

inline std::string dataDir() {
  const char* d = std::getenv("ACTIONTRANSFER_DATA");
  return d ? d : "../shared/data";
}

inline bool fileExists(const std::string& p) { return std::ifstream(p).good(); }

inline std::string readText(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string writeTemp(const std::string& name, const std::string& text) {
  const char* tmp = std::getenv("TMPDIR");
  // The process id and its start time: a later process given the same id finds nothing of this one's.
  static const std::string run = std::to_string(::getpid()) + "_" +
                                 std::to_string(std::chrono::system_clock::now().time_since_epoch().count() % 1000000007);
  std::string p = std::string(tmp ? tmp : "/tmp") + "/at_test_" + run + "_" + name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// Path of a shared data file; skips the test (with the reason) when the data is not there.
#define AT_DATA_FILE(var, rel)                                                              \
  const std::string var = dataDir() + "/" + (rel);                                          \
  if (!fileExists(var)) GTEST_SKIP() << "test data missing: " << var << " (set ACTIONTRANSFER_DATA)"
