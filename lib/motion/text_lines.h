// Splits a byte stream fed in arbitrary chunks into numbered text lines (LF or CRLF), so the
// line-based parsers (BVH motion, TRC) can stream without holding the whole file.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "common/text.h"

namespace at {

class LineSplitter {
 public:
  explicit LineSplitter(std::size_t maxLineBytes = 1 << 24) : maxLine_(maxLineBytes) {}
  // Appends bytes; complete lines become available through next().
  void feed(std::string_view bytes);
  // Marks the end of input: a last line without a newline becomes available.
  void finish();
  // Pops the next complete line (without its line break). Returns false when none is ready.
  bool next(std::string& line, int& lineNumber);
  // True when a line grew past the limit without a line break (a binary or corrupt file).
  bool overlong() const { return overlong_; }

 private:
  std::string pending_;
  std::size_t scanned_ = 0;
  std::size_t start_ = 0;
  bool finished_ = false;
  bool overlong_ = false;
  int lineNumber_ = 0;
  std::size_t maxLine_;
};

}  // namespace at
