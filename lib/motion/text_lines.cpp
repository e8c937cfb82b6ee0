#include "motion/text_lines.h"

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

}  // namespace at
