// libFuzzer target: the target profile reader (profile.json: cameras, poses, clothing offsets).
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "target/target_profile.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    at::parseTargetProfile(std::string(reinterpret_cast<const char*>(data), size), "fuzz/profile.json");
  } catch (const std::exception&) {
  }
  return 0;
}
