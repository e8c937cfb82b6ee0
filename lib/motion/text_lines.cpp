#include "motion/text_lines.h"

#include <charconv>
#include <cmath>

namespace at {

void LineSplitter::feed(std::string_view bytes) {
  // Drop consumed text now and then so the buffer stays the size of a few lines.
  if (start_ > (1 << 16) && start_ * 2 > pending_.size()) {
    pending_.erase(0, start_);
    scanned_ -= start_;
    start_ = 0;
  }
  pending_.append(bytes.data(), bytes.size());
  if (pending_.size() - start_ > maxLine_ && pending_.find('\n', start_) == std::string::npos)
    overlong_ = true;
}

void LineSplitter::finish() { finished_ = true; }

bool LineSplitter::next(std::string& line, int& lineNumber) {
  std::size_t nl = pending_.find('\n', std::max(scanned_, start_));
  if (nl == std::string::npos) {
    scanned_ = pending_.size();
    if (!finished_ || start_ >= pending_.size()) return false;
    nl = pending_.size();
  }
  std::size_t end = nl;
  if (end > start_ && pending_[end - 1] == '\r') --end;
  line.assign(pending_, start_, end - start_);
  start_ = nl + 1;
  scanned_ = start_;
  lineNumber = ++lineNumber_;
  return true;
}

std::vector<std::string_view> splitWhitespace(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::vector<std::string> splitList(std::string_view text, char separator) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(separator, start);
    if (end == std::string_view::npos) end = text.size();
    if (end > start) out.emplace_back(text.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

bool parseFiniteDouble(std::string_view text, double& value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  return ec == std::errc() && ptr == end && std::isfinite(value);
}

}  // namespace at
