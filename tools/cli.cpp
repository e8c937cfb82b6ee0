#include <filesystem>
#include "cli.h"

#include <Eigen/Geometry>

#include "common/camera.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

std::string inQuotes(const std::string& s) { return "\"" + s + "\""; }

std::string decodedVideoLine(const std::string& file) {
  return "filesrc name=input location=" + inQuotes(file) + " ! decodebin name=decode ! videoconvert ! video/x-raw,format=RGB";
}

std::vector<std::string> filesInFolder(const std::string& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.is_regular_file(ec)) files.push_back(e.path().string());
  return files;
}

std::string env(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v ? v : fallback;
}

[[noreturn]] void usageError(const std::string& what, const char* usage) {
  std::fprintf(stderr, "actiontransfer: %s\n\n%s", what.c_str(), usage);
  discardUnfinishedOutputs();
  std::exit(2);
}

Args parseArgs(int argc, char** argv, int first, const std::vector<std::string>& withValue,
               const std::vector<std::string>& flags, const char* usage, bool positional) {
  Args a;
  for (int i = first; i < argc; ++i) {
    std::string k = argv[i];
    if (k == "-h" || k == "--help") {
      std::fputs(usage, stdout);
      std::exit(0);
    }
    if (k == "-o") k = "--output";
    if (k == "-q") k = "--quiet";
    std::string v;
    if (auto eq = k.find('='); k.rfind("--", 0) == 0 && eq != std::string::npos) {
      v = k.substr(eq + 1);
      k = k.substr(0, eq);
      if (std::find(withValue.begin(), withValue.end(), k) == withValue.end()) usageError("unknown option " + k, usage);
    } else if (std::find(withValue.begin(), withValue.end(), k) != withValue.end()) {
      if (i + 1 >= argc) usageError(k + " needs a value", usage);
      v = argv[++i];
    } else if (std::find(flags.begin(), flags.end(), k) != flags.end()) {
      a.values[k] = "1";
      continue;
    } else if (positional && !k.empty() && k[0] != '-') {
      a.positional.push_back(k);
      continue;
    } else {
      usageError("unknown argument '" + k + "'", usage);
    }
    if (k == "--output") a.outputs.push_back(v);
    else a.values[k] = v;
  }
  return a;
}

GstPadProbeReturn countBuffer(GstPad*, GstPadProbeInfo*, gpointer data) {
  ++*static_cast<guint64*>(data);
  return GST_PAD_PROBE_OK;
}

std::string cameraIntrinsics(const at::Camera& c) {
  char text[128];
  std::snprintf(text, sizeof text, "%.6f,%.6f,%.6f,%.6f", c.K(0, 0), c.K(1, 1), c.K(0, 2), c.K(1, 2));
  return text;
}

std::string cameraExtrinsics(const at::Camera& c) {
  const Eigen::AngleAxisd r(c.R);
  const Eigen::Vector3d v = r.angle() * r.axis();
  char text[192];
  std::snprintf(text, sizeof text, "%.9f,%.9f,%.9f,%.9f,%.9f,%.9f", v.x(), v.y(), v.z(), c.t.x(), c.t.y(), c.t.z());
  return text;
}
