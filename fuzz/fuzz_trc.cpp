// libFuzzer target: the TRC marker-file parser.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string_view>

#include "motion/motion_stream.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    auto stream = at::makeMotionStream(at::MotionFormat::Trc, {}, "fuzz.trc");
    stream->feed(text.substr(0, size / 3));
    stream->feed(text.substr(size / 3));
    stream->finish();
    at::Skeleton s;
    while (stream->next(s)) {
    }
  } catch (const std::exception&) {
  }
  return 0;
}
