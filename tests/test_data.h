// Where the shared test data is: $ACTIONTRANSFER_DATA (meson test sets it from -Ddata_dir).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>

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

// The folder a test binary writes its files into: $TMPDIR/at_test_XXXXXX, made on first use. It
// is removed when the binary ends with every test passed; after a failure it stays, and its path
// is printed, so that what the test wrote can be looked at. Only the process that made it removes
// it (a forked child's exit does not).
class TestFolder {
 public:
  static const std::string& path() {
    static TestFolder folder;
    return folder.path_;
  }
  ~TestFolder() {
    if (::getpid() != owner_) return;
    const ::testing::UnitTest* run = ::testing::UnitTest::GetInstance();
    if (run && run->Failed()) {
      std::fprintf(stderr, "the test files are kept in %s\n", path_.c_str());
      return;
    }
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }

 private:
  TestFolder() : owner_(::getpid()) {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/at_test_XXXXXX";
    if (!::mkdtemp(pattern.data())) {
      std::perror(("cannot make a folder for the test files: " + pattern).c_str());
      std::abort();
    }
    path_ = pattern;
  }
  std::string path_;
  pid_t owner_;
};

// A file of `text` named `name` in the binary's test folder; its path.
inline std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string p = TestFolder::path() + "/" + name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// Path of a shared data file; skips the test (with the reason) when the data is not there.
#define AT_DATA_FILE(var, rel)                                                              \
  const std::string var = dataDir() + "/" + (rel);                                          \
  if (!fileExists(var)) GTEST_SKIP() << "test data missing: " << var << " (set ACTIONTRANSFER_DATA)"
