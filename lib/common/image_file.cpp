#include "common/image_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <mutex>

#include <fcntl.h>

#include <cstdio>

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/error.h"

namespace at {

namespace {
// libpng and libjpeg print their complaints ("libpng error: Read Error") straight to stderr, past
// OpenCV's log level. While OpenCV's log is off (an application's choice: the tool without
// --verbose), they are sent to /dev/null for the moment of the read; the error thrown says it.
class QuietDecoders {
 public:
  QuietDecoders() : lock_(mutex()) {
    if (cv::utils::logging::getLogLevel() >= cv::utils::logging::LOG_LEVEL_WARNING) return;
    std::fflush(stderr);
    saved_ = ::fcntl(STDERR_FILENO, F_DUPFD_CLOEXEC, 0);
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) ::dup2(null, STDERR_FILENO);
    if (null >= 0) ::close(null);
  }
  ~QuietDecoders() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, STDERR_FILENO);
    ::close(saved_);
  }
  QuietDecoders(const QuietDecoders&) = delete;
  QuietDecoders& operator=(const QuietDecoders&) = delete;

 private:
  // One read at a time, so that two never restore each other's /dev/null.
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  int saved_ = -1;
};
}  // namespace

cv::Mat readImageFile(const std::string& path, int flags) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(path, 0, errno == ENOENT ? "no such file" : std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path, 0, "a folder, not an image");
  if (S_ISREG(st.st_mode) && st.st_size == 0) throw InputError(path, 0, "empty file");
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path, 0, std::string("cannot read it (") + std::strerror(errno) + ")");
  cv::Mat image;
  try {
    QuietDecoders quiet;
    image = cv::imread(path, flags);
  } catch (const cv::Exception&) {
  }
  if (image.empty()) throw InputError(path, 0, "not an image OpenCV can read (JPEG, PNG, TIFF, WebP, ...)");
  return image;
}

}  // namespace at
