// libFuzzer target: a photo's EXIF block (libexif parses it; we read the focal length tags).
#include <cstddef>
#include <cstdint>

#include "target/photo_exif.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  at::exifFocalPixelsFromData(data, size, 3000, 4000);
  return 0;
}
