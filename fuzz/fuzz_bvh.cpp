// libFuzzer target: the BVH parser, the joint-name mapping and FK, fed in two chunks.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string_view>

#include "motion/motion_stream.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    auto stream = at::makeMotionStream(at::MotionFormat::Bvh, {}, "fuzz.bvh");
    stream->feed(text.substr(0, size / 2));
    stream->feed(text.substr(size / 2));
    stream->finish();
    at::Skeleton s;
    while (stream->next(s)) {
    }
  } catch (const std::exception&) {
    // Bad input must end in an exception, never a crash or a hang.
  }
  return 0;
}
