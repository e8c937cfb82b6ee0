// An image read from a file with the reason in the tool's words when it cannot be: no such file,
// a folder, empty, unreadable, or not an image. OpenCV's own log line about it is not needed.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace at {

// cv::imread(path, flags); throws InputError naming the file and why it could not be read.
cv::Mat readImageFile(const std::string& path, int flags);

}  // namespace at
