// libFuzzer target: the body-model readers: our .atbm model file, a .npy array, the pose JSON.
// The first byte picks the reader.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <sstream>
#include <string>

#include "body/model_file.h"
#include "body/npz.h"
#include "body/obj_export.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 3) {
      case 0: {
        std::istringstream in(bytes);
        at::loadBodyModel(in, bytes.size(), "fuzz.atbm");
        break;
      }
      case 1: at::parseNpy(bytes, "fuzz.npy"); break;
      default: at::parsePoseJson(bytes, "fuzz.json"); break;
    }
  } catch (const std::exception&) {
  }
  return 0;
}
