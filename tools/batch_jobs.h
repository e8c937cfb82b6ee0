// The job list of `actiontransfer batch`: a CSV file (a header naming target, motion, output and,
// optionally, options) or a JSON array of objects with those keys. A row that cannot be read is
// kept with the reason (`problem`), so that it fails alone; a list that cannot be read at all
// (no header, not JSON) throws at::InputError naming the file and line.
#pragma once

#include <string>
#include <vector>

struct BatchJob {
  int row = 0;   // 0-based among the list's jobs (the shard counts these)
  int line = 0;  // where it is in the file (CSV line; JSON: element number + 1)
  std::string target, motion, output;
  std::vector<std::string> options;
  std::string problem;  // set: the job fails with this, unrun
  // The result.
  std::string status = "pending", reason;
  double seconds = 0;
};

// `text` is the list's contents; `path` names it in errors. JSON when it starts with '['.
std::vector<BatchJob> parseJobList(const std::string& path, const std::string& text);
