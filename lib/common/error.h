// Exceptions thrown by libactiontransfer: they carry the file and line they are about, so a
// caller (an element, the CLI) can tell the user exactly where the input is wrong.
#pragma once

#include <stdexcept>
#include <string>

namespace at {

class InputError : public std::runtime_error {
 public:
  // line 0 means "the whole file" (for example: a file that cannot be opened).
  InputError(std::string source, int line, const std::string& what)
      : std::runtime_error(format(source, line, what)), source_(std::move(source)), line_(line) {}

  const std::string& source() const { return source_; }
  int line() const { return line_; }

 private:
  static std::string format(const std::string& source, int line, const std::string& what) {
    std::string s = source.empty() ? std::string("<input>") : source;
    if (line > 0) s += ":" + std::to_string(line);
    return s + ": " + what;
  }
  std::string source_;
  int line_;
};

}  // namespace at
