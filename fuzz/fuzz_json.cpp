// libFuzzer target: the JSON skeleton-sequence reader.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "motion/json_skeleton.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    at::parseJsonSequence(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const std::exception&) {
  }
  return 0;
}
