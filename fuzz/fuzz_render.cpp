// libFuzzer target: the renderer's text settings: intrinsics, extrinsics and background colours
// (the strings smplrender's properties take). The first byte picks the parser.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "common/camera.h"
#include "render/mesh_renderer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 3) {
      case 0: at::parseIntrinsics(text); break;
      case 1: {
        Eigen::Matrix3d R;
        Eigen::Vector3d t;
        at::parseExtrinsics(text, R, t);
        break;
      }
      default:
        if (!text.empty() && text[0] == '#') at::parseBackground(text);  // not file names
        break;
    }
  } catch (const std::exception&) {
  }
  return 0;
}
