// What the actiontransfer subcommands share: option parsing and running a pipeline.
#pragma once

#include <gst/gst.h>

#include "pipeline_watch.h"

#include <functional>
#include <map>
#include <string>
#include <vector>

struct Args {
  std::map<std::string, std::string> values;
  std::vector<std::string> outputs;     // every -o / --output, in order
  std::vector<std::string> positional;  // arguments without a dash, where the command takes them
  bool flag(const std::string& k) const { return values.count(k) > 0; }
  std::string get(const std::string& k, const std::string& d = "") const {
    auto it = values.find(k);
    return it == values.end() ? d : it->second;
  }
};

// The regular files directly in `dir` (a target profile's), for an output's check against its inputs.
std::vector<std::string> filesInFolder(const std::string& dir);

// The environment variable's value, or `fallback` when it is not set.
std::string env(const char* name, const char* fallback);

// A value in double quotes, for a gst-launch description (a path with spaces stays one value).
std::string inQuotes(const std::string& s);
// A video file decoded to RGB frames, as a gst-launch description (elements named "input" and
// "decode" for PipelineWatch's messages).
std::string decodedVideoLine(const std::string& file);

// Prints the problem and the usage, exits with status 2.
[[noreturn]] void usageError(const std::string& what, const char* usage);
// -h/--help print `usage` and exit 0; -o is --output, -q is --quiet; "--key=value" works too.
Args parseArgs(int argc, char** argv, int first, const std::vector<std::string>& withValue,
               const std::vector<std::string>& flags, const char* usage, bool positional = false);
// The target step from `target`'s options (cmd_target.cpp), for `target` and the one-shot `transfer`.
void makeTarget(const std::vector<std::string>& photos, const Args& a, const std::string& out, const char* usage);
const std::vector<std::string>& targetOptions();  // the options makeTarget reads that take a value

namespace at {
struct Camera;
}
// smplrender's intrinsics ("fx,fy,cx,cy") and extrinsics ("rx,ry,rz,tx,ty,tz", Rodrigues) of a camera.
std::string cameraIntrinsics(const at::Camera& c);
std::string cameraExtrinsics(const at::Camera& c);

// A pad probe counting buffers into the guint64 `data` points at.
GstPadProbeReturn countBuffer(GstPad*, GstPadProbeInfo*, gpointer data);
