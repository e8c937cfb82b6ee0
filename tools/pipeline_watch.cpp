#include "pipeline_watch.h"

#include <gst/app/gstappsink.h>
#include <gst/pbutils/missing-plugins.h>
#include <gst/video/video.h>

#include <opencv2/imgcodecs.hpp>

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <sys/stat.h>
#include <utility>

namespace {

Progress* activeProgress = nullptr;  // the one open progress line, ended before any message

std::string fileName(const std::string& path) { return path.empty() ? "the input" : path; }

// Which Debian package brings a decoder for these caps (the missing-plugin message's detail).
std::string decoderPackage(const std::string& detail) {
  for (const char* good : {"video/x-vp8", "video/x-vp9", "image/jpeg", "image/png", "video/x-theora"})
    if (detail.find(good) != std::string::npos) return "gstreamer1.0-plugins-good";
  return "gstreamer1.0-libav";  // FFmpeg's decoders: H.264, H.265, MPEG-4, ProRes, AV1, ...
}

bool hasVideoPad(GstElement* bin) {  // does anything inside the decoder see a video stream?
  bool found = false;
  GstIterator* it = gst_bin_iterate_recurse(GST_BIN(bin));
  GValue v = G_VALUE_INIT;
  while (!found && gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    GstElement* e = GST_ELEMENT(g_value_get_object(&v));
    GstIterator* pads = gst_element_iterate_pads(e);
    GValue p = G_VALUE_INIT;
    while (!found && gst_iterator_next(pads, &p) == GST_ITERATOR_OK) {
      GstCaps* caps = gst_pad_get_current_caps(GST_PAD(g_value_get_object(&p)));
      if (caps) {
        const char* name = gst_structure_get_name(gst_caps_get_structure(caps, 0));
        found = g_str_has_prefix(name, "video/") && !g_str_has_prefix(name, "video/quicktime") &&
                !g_str_has_prefix(name, "video/x-matroska") && !g_str_has_prefix(name, "video/webm") &&
                !g_str_has_prefix(name, "video/x-msvideo") && !g_str_has_prefix(name, "video/mpegts");
        gst_caps_unref(caps);
      }
      g_value_reset(&p);
    }
    g_value_unset(&p);
    gst_iterator_free(pads);
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
  return found;
}

// Is the first element downstream of the decoder linked (did a video stream come out)?
bool decoderLinked(GstElement* decode) {
  bool linked = false;
  GstIterator* it = gst_element_iterate_src_pads(decode);
  GValue v = G_VALUE_INIT;
  while (!linked && gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
    linked = gst_pad_is_linked(GST_PAD(g_value_get_object(&v)));
    g_value_reset(&v);
  }
  g_value_unset(&v);
  gst_iterator_free(it);
  return linked;
}

}  // namespace

std::string debianPackageOfElement(const std::string& element) {
  // The elements the tool's own pipelines use; scripts/check-packages compares each with dpkg.
  static const std::map<std::string, std::string> packages = {
      {"filesrc", "libgstreamer1.0-0"},                  // element
      {"filesink", "libgstreamer1.0-0"},                 // element
      {"queue", "libgstreamer1.0-0"},                    // element
      {"tee", "libgstreamer1.0-0"},                      // element
      {"decodebin", "gstreamer1.0-plugins-base"},        // element
      {"videoconvert", "gstreamer1.0-plugins-base"},     // element
      {"videoscale", "gstreamer1.0-plugins-base"},       // element
      {"videorate", "gstreamer1.0-plugins-base"},        // element
      {"appsink", "gstreamer1.0-plugins-base"},          // element
      {"h264parse", "gstreamer1.0-plugins-bad"},         // element
      {"x264enc", "gstreamer1.0-plugins-ugly"},          // element
      {"mp4mux", "gstreamer1.0-plugins-good"},           // element
      {"matroskamux", "gstreamer1.0-plugins-good"},      // element
      {"webmmux", "gstreamer1.0-plugins-good"},          // element
      {"vp8enc", "gstreamer1.0-plugins-good"},           // element
      {"pngenc", "gstreamer1.0-plugins-good"},           // element
      {"multifilesink", "gstreamer1.0-plugins-good"},    // element
      {"avdec_h264", "gstreamer1.0-libav"},              // element
  };
  const auto it = packages.find(element);
  return it == packages.end() ? "" : it->second;
}

GstElement* launchPipeline(const std::string& line) {
  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch_full(line.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (pipeline && !err) return pipeline;
  if (pipeline) gst_object_unref(pipeline);
  std::string what = err ? err->message : "cannot build the pipeline";
  if (err && g_error_matches(err, GST_PARSE_ERROR, GST_PARSE_ERROR_NO_SUCH_ELEMENT)) {
    // The message is: no element "h264parse".
    const auto a = what.find('"'), b = what.rfind('"');
    const std::string element = a != std::string::npos && b > a ? what.substr(a + 1, b - a - 1) : what;
    const std::string package = debianPackageOfElement(element);
    what = "the GStreamer element " + element + " is not installed" +
           (package.empty() ? "" : ": install " + package + " (scripts/setup does)");
  }
  g_clear_error(&err);
  throw PipelineFailure(what);
}

double stallSeconds() {
  const char* v = std::getenv("ACTIONTRANSFER_STALL_SECONDS");
  const double s = v ? std::atof(v) : 60.0;
  return s > 0 ? s : 60.0;
}

PipelineWatch::PipelineWatch(GstElement* pipeline, PipelineFiles files)
    : pipeline_(pipeline), bus_(gst_element_get_bus(pipeline)), files_(std::move(files)),
      last_(std::chrono::steady_clock::now()), stallLimit_(stallSeconds()) {
  input_ = gst_bin_get_by_name(GST_BIN(pipeline), "input");
  decode_ = gst_bin_get_by_name(GST_BIN(pipeline), "decode");
  mux_ = gst_bin_get_by_name(GST_BIN(pipeline), "mux");
  output_ = gst_bin_get_by_name(GST_BIN(pipeline), "output");
}

PipelineWatch::~PipelineWatch() {
  for (GstElement* e : {input_, decode_, mux_, output_})
    if (e) gst_object_unref(e);
  gst_object_unref(bus_);
}

bool PipelineWatch::isInput(GstObject* src) const {
  for (GstElement* e : {input_, decode_})
    if (e && (src == GST_OBJECT(e) || gst_object_has_as_ancestor(src, GST_OBJECT(e)))) return true;
  return false;
}

bool PipelineWatch::isOutput(GstObject* src) const {
  for (GstElement* e : {mux_, output_})
    if (e && (src == GST_OBJECT(e) || gst_object_has_as_ancestor(src, GST_OBJECT(e)))) return true;
  return false;
}

void PipelineWatch::fail(const std::string& what) const {
  // filesink quotes the name it writes (.NAME.part); the user knows NAME.
  std::string said = what;
  const std::string name = std::filesystem::path(files_.output).filename().string();
  if (!name.empty()) {
    const std::string part = "." + name + ".part";
    for (std::size_t at; (at = said.find(part)) != std::string::npos;) said.replace(at, part.size(), name);
  }
  throw PipelineFailure(said);
}

bool PipelineWatch::poll(GstClockTime wait) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(wait);
  while (!eos_) {
    const auto now = std::chrono::steady_clock::now();
    const GstClockTime left = now < until ? std::chrono::duration_cast<std::chrono::nanoseconds>(until - now).count() : 0;
    GstMessage* msg = gst_bus_timed_pop(bus_, left);
    if (!msg) break;
    try {
      handle(msg);
    } catch (...) {
      gst_message_unref(msg);
      throw;
    }
    gst_message_unref(msg);
  }
  if (eos_) return true;
  const double quiet = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count();
  if (quiet > stallLimit_)
    fail(fileName(files_.input) + ": no data for " + std::to_string(static_cast<int>(quiet)) +
         " s: the stream stalled (truncated or damaged?; ACTIONTRANSFER_STALL_SECONDS sets the limit)");
  return false;
}

void PipelineWatch::handle(GstMessage* msg) {
  GstObject* src = GST_MESSAGE_SRC(msg);
  const std::string in = fileName(files_.input);
  switch (GST_MESSAGE_TYPE(msg)) {
    case GST_MESSAGE_EOS:
      eos_ = true;
      return;
    case GST_MESSAGE_LATENCY:  // an element's processing time changed: the sinks wait that much more or less
      gst_bin_recalculate_latency(GST_BIN(pipeline_));
      return;
    case GST_MESSAGE_ELEMENT:
      if (gst_is_missing_plugin_message(msg)) {
        gchar* detail = gst_missing_plugin_message_get_installer_detail(msg);
        gchar* description = gst_missing_plugin_message_get_description(msg);
        const std::string d = detail ? detail : "", what = description ? description : "a plug-in";
        g_free(detail);
        g_free(description);
        // A missing audio decoder does not matter; a missing video decoder or demuxer does.
        if (d.find("decoder-video/") != std::string::npos || d.find("decoder-image/") != std::string::npos) {
          std::string codec = what;
          if (const auto pos = codec.rfind(" decoder"); pos != std::string::npos) codec.erase(pos);
          fail(in + ": no decoder for " + codec + " video: install " + decoderPackage(d));
        }
        if (d.find("|demuxer-") != std::string::npos || d.find("|decoder-") == std::string::npos)
          fail(in + ": cannot be read: GStreamer has no " + what + " (install gstreamer1.0-plugins-good, -bad and -libav)");
      }
      return;
    case GST_MESSAGE_WARNING: {
      GError* err = nullptr;
      gst_message_parse_warning(msg, &err, nullptr);
      const std::string m = err->message;
      g_error_free(err);
      if (decode_ && src == GST_OBJECT(decode_) && m.find("Delayed linking failed") != std::string::npos) {
        // decodebin has exposed its streams and the video chain took none of them.
        if (decoderLinked(decode_)) return;  // an audio stream beside the video: fine
        fail(hasVideoPad(decode_) ? in + ": truncated or damaged: its video stream gives no frames"
                                  : in + ": no video stream (audio only?)");
      }
      printWarning(isInput(src) ? in + ": " + m : m);
      return;
    }
    case GST_MESSAGE_ERROR: {
      GError* err = nullptr;
      gchar* dbg = nullptr;
      gst_message_parse_error(msg, &err, &dbg);
      std::string m = err->message;
      const std::string debug = dbg ? dbg : "";
      const bool noSpace = g_error_matches(err, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_NO_SPACE_LEFT);
      const bool typeNotFound = g_error_matches(err, GST_STREAM_ERROR, GST_STREAM_ERROR_TYPE_NOT_FOUND);
      const bool missing = g_error_matches(err, GST_CORE_ERROR, GST_CORE_ERROR_MISSING_PLUGIN) ||
                           g_error_matches(err, GST_STREAM_ERROR, GST_STREAM_ERROR_CODEC_NOT_FOUND);
      const bool demux = g_error_matches(err, GST_STREAM_ERROR, GST_STREAM_ERROR_DEMUX) ||
                         g_error_matches(err, GST_STREAM_ERROR, GST_STREAM_ERROR_DECODE) ||
                         g_error_matches(err, GST_STREAM_ERROR, GST_STREAM_ERROR_FORMAT);
      g_error_free(err);
      g_free(dbg);
      if (g_getenv("ACTIONTRANSFER_DEBUG")) std::fprintf(stderr, "  (%s)\n", debug.c_str());
      if (isOutput(src)) {
        const std::string out = files_.output.empty() ? "the output" : files_.output;
        if (noSpace) fail(out + ": cannot write: no space left on the device");
        // filesink says which errno in its debug text ("... : No space left on device").
        const auto colon = debug.rfind(": ");
        fail(out + ": cannot write (" + m + (colon != std::string::npos ? " " + debug.substr(colon + 2) : "") + ")");
      }
      if (isInput(src)) {
        if (typeNotFound) fail(in + ": not a video or motion file GStreamer can read (" + m + ")");
        if (missing) {
          const auto pos = debug.find("Missing decoder: ");
          const std::string codec = pos != std::string::npos ? debug.substr(pos + 17, debug.find(" (", pos + 17) - pos - 17) : "its codec";
          fail(in + ": no decoder for " + codec + " video: install " + decoderPackage(debug));
        }
        if (demux || m.find("no playable streams") != std::string::npos || m.find("invalid") != std::string::npos)
          fail(in + ": truncated or damaged (" + m + ")");
        if (m.find("no data") != std::string::npos) fail(in + ": empty (" + m + ")");
        fail(in + ": " + m);
      }
      fail(m);
    }
    default:
      return;
  }
}

void runPipeline(GstElement* pipeline, const PipelineFiles& files, const guint64& frames, const std::function<void()>& tick) {
  PipelineWatch watch(pipeline, files);
  struct Stop {  // NULL on every way out
    GstElement* p;
    ~Stop() { gst_element_set_state(p, GST_STATE_NULL); }
  } stop{pipeline};
  gst_element_set_state(pipeline, GST_STATE_PLAYING);  // a failure to start is on the bus
  guint64 seen = 0;
  while (!watch.poll(500 * GST_MSECOND)) {
    if (frames != seen) {
      seen = frames;
      watch.progressed();
    }
    if (tick) tick();
  }
  if (tick) tick();
  if (frames == 0) throw PipelineFailure(fileName(files.input) + ": no frames came out of it (empty, truncated or damaged?)");
}

namespace {
// The same file: one inode, or one path once links and dots are resolved (for names that do not
// exist yet, the folder's links).
bool sameFile(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  std::error_code ea, eb;
  const std::filesystem::path pa = std::filesystem::weakly_canonical(a, ea), pb = std::filesystem::weakly_canonical(b, eb);
  return !ea && !eb && pa == pb;
}
}  // namespace

namespace {
// A frame pattern's one number: "frame_%04d.png" -> prefix "frame_", suffix ".png"; false for a
// name with no '%', or with anything but one %d or %0Nd.
bool splitPattern(const std::string& name, std::string& prefix, std::string& suffix) {
  const auto at = name.find('%');
  if (at == std::string::npos) return false;
  std::size_t k = at + 1;
  while (k < name.size() && std::isdigit(static_cast<unsigned char>(name[k]))) ++k;
  if (k >= name.size() || name[k] != 'd' || k - at > 4 || name.find('%', k) != std::string::npos) return false;
  prefix = name.substr(0, at), suffix = name.substr(k + 1);
  return true;
}
}  // namespace

void refuseOutputOverInputs(const std::string& output, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  if (output.empty()) return;
  struct stat st {};
  // Devices and pipes (/dev/null, /dev/stdout to a terminal) are not files a run could destroy.
  if (::stat(output.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode)) return;
  std::error_code ec;
  const fs::path out(output);
  std::string prefix, suffix;
  const bool pattern = splitPattern(out.filename().string(), prefix, suffix);
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    bool same = sameFile(output, input);
    const fs::path in(input);
    if (!same && pattern) {  // frame_%04d.png against frame_0003.png: the same folder, digits between
      const fs::path inDir = fs::weakly_canonical(in.parent_path().empty() ? "." : in.parent_path(), ec);
      const fs::path outDir = fs::weakly_canonical(out.parent_path().empty() ? "." : out.parent_path(), ec);
      const std::string name = in.filename().string();
      if (inDir == outDir && name.size() > prefix.size() + suffix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
        const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
        same = std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c); });
      }
    }
    if (same)
      throw PipelineFailure(output + ": is the input " + input + "; writing it would destroy the input (give another output name)");
  }
}

void refuseInputsInsideFolder(const std::string& folder, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = fs::weakly_canonical(folder, ec);
  if (ec || dir.empty()) return;
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    const fs::path in = fs::weakly_canonical(input, ec);
    if (ec) continue;
    auto d = dir.begin(), i = in.begin();
    while (d != dir.end() && i != in.end() && *d == *i) ++d, ++i;
    if (d == dir.end() || (std::next(d) == dir.end() && d->empty()))
      throw PipelineFailure(folder + ": holds the input " + input +
                            "; the new folder replaces it whole, which would delete the input (give another output name)");
  }
}

namespace {
// The name of frame `i` of a pattern (frame_%04d.png); the pattern's one number is all it takes.
std::string patternFrame(const std::string& pattern, int i) {
  char name[4096];
  std::snprintf(name, sizeof name, pattern.c_str(), i);
  return name;
}
}  // namespace

namespace {
// The outputs under way, so that a usage error's exit (which runs no destructors) removes their
// temporary names too.
std::set<OutputFile*>& unfinishedOutputs() {
  static std::set<OutputFile*> outputs;
  return outputs;
}

// Names of the system's own files (/dev/stdout, /dev/null, /proc/self/fd/1): written where they
// are, whatever they lead to.
bool systemName(const std::string& path) {
  std::error_code ec;
  const std::string p = std::filesystem::absolute(path, ec).lexically_normal().string();
  return p.rfind("/dev/", 0) == 0 || p.rfind("/proc/", 0) == 0;
}
}  // namespace

static std::set<OutputFolder*>& unfinishedFolders() {
  static std::set<OutputFolder*> folders;
  return folders;
}

void discardUnfinishedOutputs() {
  for (OutputFile* o : std::set<OutputFile*>(unfinishedOutputs())) o->discard();
  for (OutputFolder* o : std::set<OutputFolder*>(unfinishedFolders())) o->discard();
}

OutputFile::OutputFile(std::string path, const std::vector<std::string>& inputs) : path_(std::move(path)) {
  namespace fs = std::filesystem;
  refuseOutputOverInputs(path_, inputs);
  pattern_ = path_.find('%') != std::string::npos;
  struct stat st {};
  const bool exists = ::stat(path_.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) throw PipelineFailure(path_ + ": is a folder, not a file");
  const fs::path p(path_);
  if (pattern_) {
    // The frames go to a hidden folder beside them, and into place when all are written: the
    // frames of an earlier run stay as they were until then.
    std::string prefix, suffix;
    if (!splitPattern(p.filename().string(), prefix, suffix))
      throw PipelineFailure(path_ + ": a frame pattern has one %d or %04d in the file's name, and no other '%'");
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (!fs::is_directory(dir) || ::access(dir.c_str(), W_OK) != 0)
      throw PipelineFailure(path_ + ": cannot write here (" + dir.string() + " is not a writable folder)");
    std::string folder = "." + p.filename().string() + ".part";
    std::replace(folder.begin(), folder.end(), '%', '_');
    partFolder_ = (dir / folder).string();
    std::error_code ec;
    fs::remove_all(partFolder_, ec);
    if (!fs::create_directory(partFolder_, ec) || ec)
      throw PipelineFailure(path_ + ": cannot write here (" + (ec ? ec.message() : std::string("cannot make a folder")) + ")");
    write_ = (fs::path(partFolder_) / p.filename()).string();
    unfinishedOutputs().insert(this);
    return;
  }
  if ((exists && !S_ISREG(st.st_mode)) || systemName(path_)) {
    // A device, a pipe, or the system's name for one: written where it is. Opening a pipe to try
    // it would wait for its reader and then hand that reader an end of file.
    write_ = path_;
    if (::access(path_.c_str(), W_OK) != 0) throw PipelineFailure(path_ + ": cannot write here (" + std::strerror(errno) + ")");
    return;
  }
  write_ = (p.parent_path() / ("." + p.filename().string() + ".part")).string();
  // Can the place be written at all? Say so now, not after the first frames.
  FILE* f = std::fopen(write_.c_str(), "w");
  if (!f) throw PipelineFailure(path_ + ": cannot write here (" + std::strerror(errno) + ")");
  std::fclose(f);
  unfinishedOutputs().insert(this);
}

OutputFile::~OutputFile() { discard(); }

void OutputFile::discard() {
  unfinishedOutputs().erase(this);
  if (committed_) return;
  committed_ = true;  // nothing left to remove
  std::error_code ec;
  if (pattern_) std::filesystem::remove_all(partFolder_, ec);
  else if (write_ != path_) std::remove(write_.c_str());
}

void OutputFile::commit() {
  if (pattern_) {
    // This run's frames (multifilesink counts from 0) into place, then the earlier run's frames
    // past them removed: the frames there are this run's alone.
    int i = 0;
    for (;; ++i) {
      const std::string from = patternFrame(write_, i);
      if (::access(from.c_str(), F_OK) != 0) break;
      if (std::rename(from.c_str(), patternFrame(path_, i).c_str()) != 0)
        throw PipelineFailure(patternFrame(path_, i) + ": cannot write (" + std::strerror(errno) + ")");
    }
    while (std::remove(patternFrame(path_, i).c_str()) == 0) ++i;
    std::error_code ec;
    std::filesystem::remove_all(partFolder_, ec);
  } else if (write_ != path_ && std::rename(write_.c_str(), path_.c_str()) != 0) {
    throw PipelineFailure(path_ + ": cannot write (" + std::strerror(errno) + ")");
  }
  committed_ = true;
  unfinishedOutputs().erase(this);
}

void writeFileWhole(const std::string& path, const std::string& bytes, const std::vector<std::string>& inputs) {
  OutputFile out(path, inputs);
  FILE* f = std::fopen(out.writePath().c_str(), "wb");
  if (!f) throw PipelineFailure(path + ": cannot write here (" + std::strerror(errno) + ")");
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int error = errno;
  if (std::fclose(f) != 0 || !written) throw PipelineFailure(path + ": cannot write (" + std::strerror(written ? errno : error) + ")");
  out.commit();
}

void writeImageFile(const std::string& path, const cv::Mat& image, const std::vector<std::string>& inputs) {
  const std::string ext = std::filesystem::path(path).extension().string();
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = !ext.empty() && cv::imencode(ext, image, bytes);
  } catch (const cv::Exception&) {
  }
  if (!ok) throw PipelineFailure(path + ": cannot write an image of that kind (name it .png or .jpg)");
  writeFileWhole(path, std::string(bytes.begin(), bytes.end()), inputs);
}

OutputFolder::OutputFolder(std::string path, const std::vector<std::string>& inputs) : path_(std::move(path)) {
  namespace fs = std::filesystem;
  refuseOutputOverInputs(path_, inputs);
  refuseInputsInsideFolder(path_, inputs);
  std::error_code ec;
  if (fs::exists(path_, ec) && !fs::is_directory(path_, ec)) throw PipelineFailure(path_ + ": exists and is not a folder");
  fs::path p = fs::path(path_).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  write_ = (p.parent_path() / ("." + p.filename().string() + ".part")).string();
  fs::remove_all(write_, ec);
  if (!fs::create_directories(write_, ec) || ec)
    throw PipelineFailure(path_ + ": cannot write here (" + (ec ? ec.message() : std::string("cannot make a folder")) + ")");
  unfinishedFolders().insert(this);
}

OutputFolder::~OutputFolder() { discard(); }

void OutputFolder::discard() {
  unfinishedFolders().erase(this);
  std::error_code ec;
  if (!committed_) std::filesystem::remove_all(write_, ec);
  committed_ = true;
}

void OutputFolder::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const std::string old = write_ + ".old";
  const bool replacing = fs::exists(path_, ec);
  fs::remove_all(old, ec);  // left by a run killed between the two renames
  ec.clear();
  if (replacing) fs::rename(path_, old, ec);
  if (!ec) fs::rename(write_, path_, ec);
  if (ec) throw PipelineFailure(path_ + ": cannot put the new profile in place (" + ec.message() + ")");
  if (replacing) fs::remove_all(old, ec);
  committed_ = true;
  unfinishedFolders().erase(this);
}

Progress::Progress() : terminal_(isatty(STDERR_FILENO)), lastLine_(std::chrono::steady_clock::now()) { activeProgress = this; }

Progress::~Progress() {
  finish();
  if (activeProgress == this) activeProgress = nullptr;
}

void Progress::update(const std::string& text, double fraction) {
  if (terminal_) {
    std::fprintf(stderr, "\r%s\033[K", text.c_str());
    std::fflush(stderr);
    open_ = true;
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  const int decile = fraction >= 0 ? static_cast<int>(fraction * 10 + 1e-9) : -1;
  const bool due = fraction >= 0 ? decile > lastDecile_ : now - lastLine_ > std::chrono::seconds(10);
  if (!due) return;
  lastDecile_ = decile;
  lastLine_ = now;
  std::fprintf(stderr, "%s\n", text.c_str());
}

void Progress::finish() {
  if (open_) std::fputc('\n', stderr);
  open_ = false;
}

void endProgressLine() {
  if (activeProgress) activeProgress->finish();
}

void printWarning(const std::string& what) {
  endProgressLine();  // the progress line starts afresh after the warning
  std::fprintf(stderr, "actiontransfer: warning: %s\n", what.c_str());
}

FramePuller::FramePuller(const std::string& line, const std::string& file)
    : pipeline_(launchPipeline(line + " ! appsink name=sink sync=false max-buffers=2")),
      sink_(gst_bin_get_by_name(GST_BIN(pipeline_), "sink")),
      watch_(std::make_unique<PipelineWatch>(pipeline_, PipelineFiles{file, ""})) {
  gst_element_set_state(pipeline_, GST_STATE_PLAYING);
}

FramePuller::~FramePuller() {
  watch_.reset();
  gst_element_set_state(pipeline_, GST_STATE_NULL);
  gst_object_unref(sink_);
  gst_object_unref(pipeline_);
}

bool FramePuller::pullSample(const std::function<void(GstSample*)>& use) {
  GstSample* sample = nullptr;
  while (!(sample = gst_app_sink_try_pull_sample(GST_APP_SINK(sink_), 200 * GST_MSECOND))) {
    if (gst_app_sink_is_eos(GST_APP_SINK(sink_))) {
      watch_->poll(0);  // an error that came with the end
      return false;
    }
    if (watch_->poll(0)) return false;
  }
  watch_->progressed();
  use(sample);
  gst_sample_unref(sample);
  return true;
}

bool FramePuller::pull(cv::Mat& out, const std::function<void(GstBuffer*)>& inspect) {
  return pullSample([&](GstSample* sample) {
    GstVideoInfo info;
    gst_video_info_from_caps(&info, gst_sample_get_caps(sample));
    GstBuffer* buffer = gst_sample_get_buffer(sample);
    if (inspect) inspect(buffer);
    GstMapInfo map;
    gst_buffer_map(buffer, &map, GST_MAP_READ);
    const int channels = GST_VIDEO_INFO_N_COMPONENTS(&info);
    cv::Mat(GST_VIDEO_INFO_HEIGHT(&info), GST_VIDEO_INFO_WIDTH(&info), CV_8UC(channels), map.data,
            GST_VIDEO_INFO_PLANE_STRIDE(&info, 0))
        .copyTo(out);
    gst_buffer_unmap(buffer, &map);
  });
}
