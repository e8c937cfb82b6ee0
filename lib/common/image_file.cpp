#include "common/image_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <opencv2/imgcodecs.hpp>

#include "common/error.h"

namespace at {

cv::Mat readImageFile(const std::string& path, int flags) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(path, 0, errno == ENOENT ? "no such file" : std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path, 0, "a folder, not an image");
  if (S_ISREG(st.st_mode) && st.st_size == 0) throw InputError(path, 0, "empty file");
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path, 0, std::string("cannot read it (") + std::strerror(errno) + ")");
  cv::Mat image;
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception&) {
  }
  if (image.empty()) throw InputError(path, 0, "not an image OpenCV can read (JPEG, PNG, TIFF, WebP, ...)");
  return image;
}

}  // namespace at
