#include "batch_jobs.h"

#include <glib.h>

#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/error.h"

namespace {

// One CSV record (RFC 4180: quoted fields, "" inside quotes); false when a quote is left open.
bool splitCsv(const std::string& line, std::vector<std::string>& fields) {
  fields.clear();
  std::string f;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') f += '"', ++i;
      else if (c == '"') quoted = false;
      else f += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.push_back(f), f.clear();
    } else if (c != '\r') {
      f += c;
    }
  }
  fields.push_back(f);
  return !quoted;
}

std::string trimmed(const std::string& s) {
  const auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// Shell-like words (quotes, escapes) of an options field; false with the reason when malformed.
bool splitOptions(const std::string& text, std::vector<std::string>& out, std::string& why) {
  out.clear();
  if (trimmed(text).empty()) return true;
  gchar** argv = nullptr;
  GError* error = nullptr;
  if (!g_shell_parse_argv(text.c_str(), nullptr, &argv, &error)) {
    why = std::string("options: ") + (error ? error->message : "cannot be split into words");
    g_clear_error(&error);
    return false;
  }
  for (gchar** a = argv; *a; ++a) out.emplace_back(*a);
  g_strfreev(argv);
  return true;
}

std::vector<BatchJob> readCsvJobs(const std::string& path, const std::string& text) {
  std::istringstream in(text);
  std::string line;
  int number = 0;
  std::vector<std::string> header, fields;
  std::map<std::string, int> column;
  while (std::getline(in, line)) {
    ++number;
    if (trimmed(line).empty() || trimmed(line)[0] == '#') continue;
    if (!splitCsv(line, header)) throw at::InputError(path, number, "the header has an unclosed quote");
    break;
  }
  for (std::size_t i = 0; i < header.size(); ++i) column[trimmed(header[i])] = static_cast<int>(i);
  for (const char* need : {"target", "motion", "output"})
    if (!column.count(need))
      throw at::InputError(path, number, std::string("the header names no '") + need +
                                             "' column (it needs target, motion, output and, optionally, options)");
  for (const auto& [name, index] : column)
    if (name != "target" && name != "motion" && name != "output" && name != "options")
      throw at::InputError(path, number, "unknown column '" + name + "' (target, motion, output, options)");
  std::vector<BatchJob> jobs;
  while (std::getline(in, line)) {
    ++number;
    if (trimmed(line).empty() || trimmed(line)[0] == '#') continue;
    BatchJob j;
    j.row = static_cast<int>(jobs.size());
    j.line = number;
    if (!splitCsv(line, fields)) {
      j.problem = "an unclosed quote";
    } else if (fields.size() != header.size()) {
      j.problem = std::to_string(fields.size()) + " fields where the header has " + std::to_string(header.size());
    } else {
      j.target = trimmed(fields[column["target"]]);
      j.motion = trimmed(fields[column["motion"]]);
      j.output = trimmed(fields[column["output"]]);
      if (column.count("options")) splitOptions(fields[column["options"]], j.options, j.problem);
    }
    jobs.push_back(j);
  }
  return jobs;
}

std::vector<BatchJob> readJsonJobs(const std::string& path, const std::string& text) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw at::InputError(path, 0, std::string("not JSON: ") + e.what());
  }
  if (!doc.is_array()) throw at::InputError(path, 0, "not a JSON array of jobs");
  std::vector<BatchJob> jobs;
  for (std::size_t i = 0; i < doc.size(); ++i) {
    BatchJob j;
    j.row = static_cast<int>(i);
    j.line = static_cast<int>(i) + 1;
    const nlohmann::json& o = doc[i];
    auto text = [&](const char* key) -> std::string {
      if (!o.contains(key)) return "";
      if (!o[key].is_string()) j.problem = std::string("'") + key + "' is not a string";
      return o[key].is_string() ? o[key].get<std::string>() : "";
    };
    if (!o.is_object()) {
      j.problem = "not an object with target, motion, output";
    } else {
      for (const auto& [key, value] : o.items())
        if (key != "target" && key != "motion" && key != "output" && key != "options")
          j.problem = "unknown key '" + key + "' (target, motion, output, options)";
      j.target = text("target"), j.motion = text("motion"), j.output = text("output");
      if (o.contains("options")) {
        if (o["options"].is_string()) {
          splitOptions(o["options"].get<std::string>(), j.options, j.problem);
        } else if (o["options"].is_array()) {
          for (const auto& a : o["options"])
            if (a.is_string()) j.options.push_back(a.get<std::string>());
            else j.problem = "'options' holds something other than strings";
        } else {
          j.problem = "'options' is neither a string nor a list of strings";
        }
      }
    }
    jobs.push_back(j);
  }
  return jobs;
}

}  // namespace

std::vector<BatchJob> parseJobList(const std::string& path, const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  return first != std::string::npos && text[first] == '[' ? readJsonJobs(path, text) : readCsvJobs(path, text);
}
