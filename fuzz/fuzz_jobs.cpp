// libFuzzer target: the job list of `actiontransfer batch` (CSV or JSON).
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "batch_jobs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    for (const BatchJob& j : parseJobList("fuzz.csv", text))
      if (j.row < 0 || j.line < 1) __builtin_trap();  // every row is numbered and placed
  } catch (const std::exception&) {
  }
  return 0;
}
