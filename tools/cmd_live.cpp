// actiontransfer live --target DIR: a camera (or any live source) drives the target as it comes,
// rendered to a window, a file, an RTP stream or a virtual camera. Live means the output never falls
// behind: leaky queues drop the frames the pose model has no time for instead of queueing them,
// and every stage reports what it adds in the LATENCY query. The figures a user asks of a live
// path (frames taken, shown and dropped, capture-to-output latency, memory) come with --report.
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "perception/people_tracker.h"
#include "target/target_profile.h"

namespace {

const char* kLiveUsage =
    "Usage: actiontransfer live --target DIR [SOURCE] [OUTPUT] [OPTIONS]\n"
    "\n"
    "Renders the target performing what a live camera sees, as it happens: pose, retargeting, fit\n"
    "and render run on every frame they have time for; frames that would make the output fall\n"
    "behind are dropped, never queued. Stops at Ctrl-C, at --duration, or when the source ends.\n"
    "\n"
    "Source (one; default --device /dev/video0):\n"
    "  --device DEV         a V4L2 camera (any format it offers; decoded and scaled)\n"
    "  --source PIPELINE    any live GStreamer source, as a gst-launch description, e.g.\n"
    "                       \"rtspsrc location=rtsp://cam/stream ! decodebin\" or \"videotestsrc is-live=true\"\n"
    "  --file VIDEO         a video file played as a camera delivers: in real time, each frame stamped\n"
    "                       when it is taken (for trying the live path without a camera)\n"
    "  --loop               with --file: start the file again at its end\n"
    "\n"
    "Output (one; default a window when $DISPLAY or $WAYLAND_DISPLAY is set):\n"
    "  --window             a window on the display (autovideosink)\n"
    "  -o FILE              .mkv (H.264; playable even if the run is killed), .mp4 (H.264), .webm (VP8)\n"
    "  --udp HOST:PORT      RTP H.264 over UDP; play it with\n"
    "                       gst-launch-1.0 udpsrc port=PORT caps=application/x-rtp,encoding-name=H264 !\n"
    "                       rtph264depay ! avdec_h264 ! videoconvert ! autovideosink\n"
    "  --v4l2 DEV           a v4l2loopback device: a virtual camera for video-call applications\n"
    "\n"
    "Options:\n"
    "  --size WxH           the size the camera is asked for and the pose model sees (default 640x480;\n"
    "                       another shape is fitted in with borders)\n"
    "  --fps N              the camera's rate (default 30)\n"
    "  --output-size WxH    the rendered size (default: the target photo's, fitted within 640x480)\n"
    "  --pose-model M       lite (default: the fastest), full or heavy\n"
    "  --person P           largest (default), a number (as 'actiontransfer track' shows), or x,y\n"
    "  --duration S         stop after S seconds\n"
    "  --report FILE        write the figures as JSON at the end (frames taken, shown and dropped at\n"
    "                       each stage; latency from capture to output; memory over the run)\n"
    "\n"
    "Examples:\n"
    "  actiontransfer live --target me.target\n"
    "  actiontransfer live --target me.target --device /dev/video2 --v4l2 /dev/video10\n"
    "  actiontransfer live --target me.target --file dance.mp4 --loop --udp 192.168.1.20:5000\n";

std::atomic<bool> stopAsked{false};
void askStop(int) { stopAsked = true; }

bool endsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

bool parseSize(const std::string& text, int& w, int& h) {
  const auto x = text.find('x');
  if (x == std::string::npos) return false;
  char* end = nullptr;
  w = static_cast<int>(std::strtol(text.c_str(), &end, 10));
  if (end != text.c_str() + x) return false;
  h = static_cast<int>(std::strtol(text.c_str() + x + 1, &end, 10));
  return !*end && w >= 16 && h >= 16 && w <= 7680 && h <= 7680;
}

// A camera device must exist before a pipeline is built for it: v4l2src's own error is "Cannot
// identify device", which does not say that nothing is plugged in or which devices there are.
void requireDevice(const std::string& device, const std::string& what) {
  struct stat st {};
  if (::stat(device.c_str(), &st) == 0 && S_ISCHR(st.st_mode)) return;
  std::string there;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec))
    if (e.path().filename().string().rfind("video", 0) == 0) there += (there.empty() ? "" : ", ") + e.path().string();
  throw PipelineFailure(device + ": no such " + what + " (video devices here: " + (there.empty() ? "none" : there) + ")");
}

long residentKiB() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long kib = 0;
      in >> kib;
      return kib;
    }
    in.ignore(1 << 12, '\n');
  }
  return 0;
}

// A video file delivered the way a camera delivers: decoded ahead by its own pipeline, paced by
// the clock (appsink sync=true), and pushed into the live pipeline's appsrc without timestamps, so
// appsrc stamps each frame with the running time it was taken at (do-timestamp).
class FileCamera {
 public:
  FileCamera(const std::string& file, int width, int height, int fps, bool loop, GstElement* appsrc)
      : file_(file), fps_(fps), loop_(loop), appsrc_(appsrc) {
    pipeline_ = launchPipeline("filesrc name=input location=" + inQuotes(file) +
                               " ! decodebin name=decode ! videoconvert ! videoscale add-borders=true ! videorate ! "
                               "video/x-raw,format=RGB,width=" + std::to_string(width) + ",height=" + std::to_string(height) +
                               ",framerate=" + std::to_string(fps) + "/1,pixel-aspect-ratio=1/1 ! "
                               "appsink name=sink sync=true max-buffers=2");
    sink_ = gst_bin_get_by_name(GST_BIN(pipeline_), "sink");
  }
  ~FileCamera() {
    stop();
    gst_element_set_state(pipeline_, GST_STATE_NULL);
    gst_object_unref(sink_);
    gst_object_unref(pipeline_);
  }
  void start() {
    gst_element_set_state(pipeline_, GST_STATE_PLAYING);
    thread_ = std::thread([this] { run(); });
  }
  void stop() {
    stopping_ = true;
    if (thread_.joinable()) thread_.join();
  }
  std::string error() {
    std::lock_guard<std::mutex> lock(mutex_);
    return error_;
  }
  int loops() const { return loops_; }

 private:
  void run() {
    try {
      auto watch = std::make_unique<PipelineWatch>(pipeline_, PipelineFiles{file_, ""});
      const GstClockTime duration = gst_util_uint64_scale_int(GST_SECOND, 1, fps_);
      guint64 frames = 0;
      while (!stopping_) {
        GstSample* sample = gst_app_sink_try_pull_sample(GST_APP_SINK(sink_), 100 * GST_MSECOND);
        if (!sample) {
          watch->poll(0);  // throws on an error of the file's
          if (!gst_app_sink_is_eos(GST_APP_SINK(sink_))) continue;
          if (frames == 0) throw PipelineFailure(file_ + ": no video frames in it");
          if (!loop_) break;
          // Again from the start; a new watch, since the last one has seen its EOS.
          watch = std::make_unique<PipelineWatch>(pipeline_, PipelineFiles{file_, ""});
          if (!gst_element_seek_simple(pipeline_, GST_FORMAT_TIME,
                                       static_cast<GstSeekFlags>(GST_SEEK_FLAG_FLUSH | GST_SEEK_FLAG_KEY_UNIT), 0))
            throw PipelineFailure(file_ + ": cannot seek back to the start to loop it");
          loops_++;
          continue;
        }
        watch->progressed();
        GstBuffer* frame = gst_buffer_copy(gst_sample_get_buffer(sample));  // shares the memory
        gst_sample_unref(sample);
        GST_BUFFER_PTS(frame) = GST_BUFFER_DTS(frame) = GST_CLOCK_TIME_NONE;
        GST_BUFFER_DURATION(frame) = duration;
        frames++;
        if (gst_app_src_push_buffer(GST_APP_SRC(appsrc_), frame) != GST_FLOW_OK) break;  // flushing or stopped
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = e.what();
    }
    gst_app_src_end_of_stream(GST_APP_SRC(appsrc_));
  }
  std::string file_;
  int fps_;
  bool loop_;
  GstElement* appsrc_;
  GstElement* pipeline_;
  GstElement* sink_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> loops_{0};
  std::mutex mutex_;
  std::string error_;
};

// What happens to frames on their way, counted by pad probes on the streaming threads.
struct LiveFigures {
  std::atomic<guint64> captured{0}, posed{0}, rendered{0}, shown{0};
  std::atomic<bool> stopping{false};  // the frames still coming out after a stop are not timed
  std::mutex mutex;
  std::vector<std::pair<double, double>> latency;  // (seconds since start, capture-to-output ms)
  GstElement* pipeline = nullptr;
};

GstPadProbeReturn countFrame(GstPad*, GstPadProbeInfo*, gpointer data) {
  ++*static_cast<std::atomic<guint64>*>(data);
  return GST_PAD_PROBE_OK;
}

// Frames a leaky queue dropped are not a break in the stream: without the flag the tracker,
// filters and foot contacts downstream keep their state (they start afresh on a DISCONT).
GstPadProbeReturn keepContinuity(GstPad*, GstPadProbeInfo* info, gpointer) {
  GstBuffer* buffer = GST_PAD_PROBE_INFO_BUFFER(info);
  if (GST_BUFFER_FLAG_IS_SET(buffer, GST_BUFFER_FLAG_DISCONT)) {
    buffer = gst_buffer_make_writable(buffer);
    GST_BUFFER_FLAG_UNSET(buffer, GST_BUFFER_FLAG_DISCONT);
    GST_PAD_PROBE_INFO_DATA(info) = buffer;
  }
  return GST_PAD_PROBE_OK;
}

// At the output: how long ago, by the pipeline's clock, the frame was taken (its running time).
GstPadProbeReturn measureLatency(GstPad* pad, GstPadProbeInfo* info, gpointer data) {
  auto* figures = static_cast<LiveFigures*>(data);
  GstBuffer* buffer = GST_PAD_PROBE_INFO_BUFFER(info);
  figures->shown++;
  GstClock* clock = gst_element_get_clock(figures->pipeline);
  GstEvent* event = gst_pad_get_sticky_event(pad, GST_EVENT_SEGMENT, 0);
  if (clock && event && GST_BUFFER_PTS_IS_VALID(buffer) && !figures->stopping) {
    GstSegment segment;
    gst_event_copy_segment(event, &segment);
    const GstClockTime taken = gst_segment_to_running_time(&segment, GST_FORMAT_TIME, GST_BUFFER_PTS(buffer));
    const GstClockTime now = gst_clock_get_time(clock) - gst_element_get_base_time(figures->pipeline);
    if (GST_CLOCK_TIME_IS_VALID(taken) && now >= taken) {
      std::lock_guard<std::mutex> lock(figures->mutex);
      figures->latency.emplace_back(static_cast<double>(now) / GST_SECOND, static_cast<double>(now - taken) / GST_MSECOND);
    }
  }
  if (event) gst_event_unref(event);
  if (clock) gst_object_unref(clock);
  return GST_PAD_PROBE_OK;
}

void probe(GstElement* pipeline, const char* element, const char* pad, GstPadProbeCallback callback, gpointer data) {
  GstElement* e = gst_bin_get_by_name(GST_BIN(pipeline), element);
  if (!e) throw std::logic_error(std::string("live: no element ") + element);
  GstPad* p = gst_element_get_static_pad(e, pad);
  gst_pad_add_probe(p, GST_PAD_PROBE_TYPE_BUFFER, callback, data, nullptr);
  gst_object_unref(p);
  gst_object_unref(e);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

// What the stages before the output add up to, as the LATENCY query reports it: asked upstream from
// the output's input, since a sink that does not sync (files, UDP) answers for none of it.
void askLatency(GstElement* pipeline, const std::string& element, gboolean& live, GstClockTime& min) {
  GstElement* e = gst_bin_get_by_name(GST_BIN(pipeline), element.c_str());
  GstPad* pad = e ? gst_element_get_static_pad(e, "sink") : nullptr;
  GstQuery* query = gst_query_new_latency();
  if (pad && gst_pad_peer_query(pad, query)) gst_query_parse_latency(query, &live, &min, nullptr);
  gst_query_unref(query);
  if (pad) gst_object_unref(pad);
  if (e) gst_object_unref(e);
}

// A leaky queue of `buffers` frames: the oldest goes when a new one comes and there is no room.
std::string leakyQueue(const std::string& name, int buffers) {
  return " ! queue name=" + name + " leaky=downstream max-size-buffers=" + std::to_string(buffers) +
         " max-size-bytes=0 max-size-time=0";
}

}  // namespace

int cmdLive(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2,
                           {"--target", "--device", "--source", "--file", "--output", "--udp", "--v4l2", "--size", "--fps",
                            "--output-size", "--pose-model", "--person", "--duration", "--report"},
                           {"--loop", "--window"}, kLiveUsage);
  const std::string target = a.get("--target");
  if (target.empty()) usageError("live needs --target DIR", kLiveUsage);
  const int sources = a.flag("--device") + a.flag("--source") + a.flag("--file");
  if (sources > 1) usageError("give one source: --device, --source or --file", kLiveUsage);
  if (a.flag("--loop") && !a.flag("--file")) usageError("--loop is for --file", kLiveUsage);
  const std::string out = a.outputs.empty() ? "" : a.outputs.back();
  // The report is written at the end: its name is checked now, before the camera starts.
  if (a.flag("--report")) refuseOutputOverInputs(a.get("--report"), {a.get("--file"), out});
  const bool haveDisplay = std::getenv("DISPLAY") || std::getenv("WAYLAND_DISPLAY");
  const int outputs = !out.empty() + a.flag("--udp") + a.flag("--v4l2") + a.flag("--window");
  if (outputs > 1) usageError("give one output: --window, -o FILE, --udp HOST:PORT or --v4l2 DEVICE", kLiveUsage);
  if (outputs == 0 && !haveDisplay)
    usageError("no display to show a window on: give -o FILE, --udp HOST:PORT or --v4l2 DEVICE", kLiveUsage);
  int width = 640, height = 480;
  if (a.flag("--size") && !parseSize(a.get("--size"), width, height)) usageError("--size wants WxH, 16..7680 each", kLiveUsage);
  const int fps = std::atoi(a.get("--fps", "30").c_str());
  if (fps < 1 || fps > 240) usageError("--fps must be 1..240", kLiveUsage);
  const std::string model = a.get("--pose-model", "lite");
  if (model != "lite" && model != "full" && model != "heavy") usageError("--pose-model: lite, full or heavy", kLiveUsage);
  double duration = 0;
  if (a.flag("--duration")) {
    char* end = nullptr;
    duration = std::strtod(a.get("--duration").c_str(), &end);
    if (*end || !(duration > 0)) usageError("--duration: seconds, more than 0", kLiveUsage);
  }
  if (a.flag("--person")) {
    try {
      at::PersonChoice::parse(a.get("--person"));
    } catch (const std::invalid_argument& e) {
      usageError(std::string("--") + e.what(), kLiveUsage);
    }
  }
  std::string format;
  if (!out.empty()) {
    for (const char* e : {"mp4", "webm", "mkv"})
      if (endsWith(out, std::string(".") + e)) format = e;
    if (format.empty()) usageError("-o " + out + ": name it .mkv, .mp4 or .webm", kLiveUsage);
  }
  std::string udpHost;
  int udpPort = 0;
  if (a.flag("--udp")) {
    const std::string u = a.get("--udp");
    const auto colon = u.rfind(':');
    udpPort = colon == std::string::npos ? 0 : std::atoi(u.c_str() + colon + 1);
    udpHost = colon == std::string::npos ? "" : u.substr(0, colon);
    if (udpHost.empty() || udpPort < 1 || udpPort > 65535) usageError("--udp wants HOST:PORT", kLiveUsage);
  }

  const at::TargetProfile profile = at::loadTargetProfile(target);  // a clear error before anything runs
  int outWidth = 0, outHeight = 0;
  if (a.flag("--output-size")) {
    if (!parseSize(a.get("--output-size"), outWidth, outHeight)) usageError("--output-size wants WxH, 16..7680 each", kLiveUsage);
  } else {  // the photo's shape, within 640x480, even for H.264
    const at::Camera& main = profile.views.at(profile.mainView).camera;
    const double scale = std::min(640.0 / main.width, 480.0 / main.height);
    outWidth = std::max(16, static_cast<int>(main.width * scale / 2 + 0.5) * 2);
    outHeight = std::max(16, static_cast<int>(main.height * scale / 2 + 0.5) * 2);
  }
  if (format != "webm" && !a.flag("--window") && (outWidth % 2 || outHeight % 2))
    usageError("--output-size: H.264 takes even sizes only", kLiveUsage);

  // The source, giving raw video of the asked size and at most the asked rate.
  const std::string videoCaps = "video/x-raw,width=" + std::to_string(width) + ",height=" + std::to_string(height) +
                                ",pixel-aspect-ratio=1/1";
  const std::string fit = " ! videoconvert ! videoscale add-borders=true ! videorate max-rate=" + std::to_string(fps) +
                          " ! " + videoCaps;
  std::string line, sourceName;
  if (a.flag("--file")) {
    sourceName = a.get("--file");
    if (!std::filesystem::is_regular_file(sourceName)) throw PipelineFailure(sourceName + ": no such file");
    line = "appsrc name=input is-live=true do-timestamp=true format=time max-buffers=2 leaky-type=downstream "
           "min-latency=0 caps=" + inQuotes(videoCaps + ",format=RGB,framerate=" + std::to_string(fps) + "/1") +
           " ! videoconvert";
  } else if (a.flag("--source")) {
    sourceName = "the source '" + a.get("--source") + "'";
    line = a.get("--source") + fit;
  } else {
    sourceName = a.get("--device", "/dev/video0");
    requireDevice(sourceName, "camera");
    line = "v4l2src name=input device=" + inQuotes(sourceName) + " ! decodebin" + fit;
  }
  // One person tracked: one model run a frame, the landmarks while he is followed, else the
  // detector (whom it finds is posed from the next frame). Each frame at once: the trajectory's
  // lag (100 ms offline) would take live past its 200 ms.
  line += leakyQueue("posequeue", 1) + " ! poseestimate name=pose max-people=1 split-detection=true trajectory-lag=0 layout=smpl-24 model=" + model;
  if (a.flag("--person")) line += " person=" + inQuotes(a.get("--person"));
  // In the model's own joints (layout=smpl-24), as transfer does (cmd_transfer.cpp).
  line += " ! skelretarget target=" + inQuotes(target) + " ! smplposegen target=" + inQuotes(target) +
          leakyQueue("renderqueue", 1) + " ! smplrender name=render target=" + inQuotes(target) +
          " ! video/x-raw,width=" + std::to_string(outWidth) + ",height=" + std::to_string(outHeight) +
          ",framerate=" + std::to_string(fps) + "/1" + leakyQueue("outqueue", 2) + " ! videoconvert";

  // The output; `measured` is the element whose sink pad sees the frames leave.
  std::optional<OutputFile> file;
  std::string outputName, measured = "output", measuredPad = "sink";
  const std::string h264 = " ! video/x-raw,format=I420 ! x264enc name=encode tune=zerolatency speed-preset=ultrafast "
                           "key-int-max=" + std::to_string(fps);
  if (!out.empty()) {
    std::vector<std::string> inputs = filesInFolder(target);
    inputs.push_back(a.get("--file"));
    file.emplace(out, inputs);
    outputName = out;
    if (format == "webm") line += " ! vp8enc name=encode deadline=1 cpu-used=8 lag-in-frames=0 ! webmmux name=mux";
    else line += h264 + " ! h264parse ! " + (format == "mp4" ? "mp4mux" : "matroskamux") + " name=mux";
    line += " ! filesink name=output sync=false location=" + inQuotes(file->writePath());
    measured = "encode", measuredPad = "src";
  } else if (a.flag("--udp")) {
    outputName = "udp://" + a.get("--udp");
    line += h264 + " ! rtph264pay config-interval=1 pt=96 ! udpsink name=output sync=false host=" + inQuotes(udpHost) +
            " port=" + std::to_string(udpPort);
    measured = "encode", measuredPad = "src";
  } else if (a.flag("--v4l2")) {
    outputName = a.get("--v4l2");
    requireDevice(outputName, "v4l2loopback device");
    line += " ! video/x-raw,format=YUY2 ! v4l2sink name=output sync=false device=" + inQuotes(outputName);
  } else {
    outputName = "the window";
    line += " ! autovideosink name=output sync=true";
  }

  GstElement* pipeline = launchPipeline(line);
  gboolean live = FALSE;
  GstClockTime minLatency = 0;
  struct Unref {
    GstElement* p;
    ~Unref() {
      gst_element_set_state(p, GST_STATE_NULL);
      gst_object_unref(p);
    }
  } unref{pipeline};
  LiveFigures figures;
  figures.pipeline = pipeline;
  probe(pipeline, "posequeue", "sink", countFrame, &figures.captured);
  probe(pipeline, "posequeue", "src", keepContinuity, nullptr);
  probe(pipeline, "pose", "src", countFrame, &figures.posed);
  probe(pipeline, "renderqueue", "src", keepContinuity, nullptr);
  probe(pipeline, "render", "src", countFrame, &figures.rendered);
  probe(pipeline, measured.c_str(), measuredPad.c_str(), measureLatency, &figures);

  std::unique_ptr<FileCamera> camera;
  GstElement* appsrc = a.flag("--file") ? gst_bin_get_by_name(GST_BIN(pipeline), "input") : nullptr;
  if (appsrc) {
    camera = std::make_unique<FileCamera>(sourceName, width, height, fps, a.flag("--loop"), appsrc);
    gst_object_unref(appsrc);  // the pipeline holds it
  }

  stopAsked = false;
  std::signal(SIGINT, askStop);
  std::signal(SIGTERM, askStop);
  PipelineWatch watch(pipeline, {sourceName, outputName});
  if (gst_element_set_state(pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) watch.poll(0);
  if (camera) camera->start();
  const auto start = std::chrono::steady_clock::now();
  auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  std::vector<std::pair<double, long>> memory;  // (seconds, resident KiB), once a second
  // Seconds without a frame from the source: a camera gives one every frame period, so 10 s of
  // nothing is a fault (ACTIONTRANSFER_STALL_SECONDS sets it, as for files).
  const double stall = std::getenv("ACTIONTRANSFER_STALL_SECONDS") ? stallSeconds() : 10;
  guint64 lastCaptured = 0;
  double lastFrameAt = 0, lastSample = -1;
  bool ended = false, stopping = false;
  double stopAt = 0;
  Progress progress;
  std::string failure;
  try {
    while (true) {
      if (watch.poll(200 * GST_MSECOND)) {
        ended = true;
        break;
      }
      if (camera && !camera->error().empty()) throw PipelineFailure(camera->error());
      const double t = since();
      if (figures.captured != lastCaptured) lastCaptured = figures.captured, lastFrameAt = t;
      watch.progressed();  // the watch's stall limit is for files; a live source has its own below
      if (!stopping && t - lastFrameAt > stall)
        throw PipelineFailure(sourceName + ": no frame for " + std::to_string(static_cast<int>(stall + 0.5)) + " s" +
                              (lastCaptured ? " after " + std::to_string(lastCaptured) + " frames" : "") +
                              " (a camera unplugged, a stream gone, or a source that is not live?)");
      if (t - lastSample >= 1) {
        memory.emplace_back(t, residentKiB());
        if (!stopping) askLatency(pipeline, measured, live, minLatency);
        lastSample = t;
        char text[160];
        std::snprintf(text, sizeof text, "%6.0f s  %6llu frames taken  %6llu shown  %5.1f fps", t,
                      static_cast<unsigned long long>(figures.captured.load()),
                      static_cast<unsigned long long>(figures.shown.load()), t > 0 ? figures.shown / t : 0.0);
        progress.update(text, duration > 0 ? std::min(1.0, t / duration) : -1);
      }
      if (!stopping && (stopAsked || (duration > 0 && t >= duration))) {
        // End as a recording should: EOS through the whole pipeline, so the file is finished.
        stopping = true;
        figures.stopping = true;
        stopAt = t;
        if (camera) camera->stop();  // it ends the appsrc's stream
        else gst_element_send_event(pipeline, gst_event_new_eos());
      }
      if (stopping && t - stopAt > 10) throw PipelineFailure(outputName + ": the pipeline did not finish within 10 s of stopping");
    }
  } catch (const PipelineFailure& e) {
    failure = e.what();
  }
  progress.finish();
  const double seconds = since();
  if (camera) {
    camera->stop();
    if (failure.empty() && !camera->error().empty()) failure = camera->error();
  }
  gst_element_set_state(pipeline, GST_STATE_NULL);
  if (ended && !stopping && failure.empty() && !a.flag("--file"))
    failure = sourceName + ": the live source stopped after " + std::to_string(figures.captured.load()) + " frames";
  if (file && figures.shown > 0 && (ended || stopping)) file->commit();  // what was recorded is a finished file

  // The figures: latency after the first 2 s (models warming up, the first detection).
  std::vector<double> latencies, all;
  nlohmann::json windows = nlohmann::json::array();
  {
    std::lock_guard<std::mutex> lock(figures.mutex);
    for (const auto& [t, ms] : figures.latency) {
      all.push_back(ms);
      if (t >= 2) latencies.push_back(ms);
    }
    for (double from = 0; from < seconds; from += 10) {
      std::vector<double> w;
      for (const auto& [t, ms] : figures.latency)
        if (t >= from && t < from + 10) w.push_back(ms);
      if (!w.empty()) windows.push_back({{"from_s", from}, {"frames", w.size()}, {"median_ms", percentile(w, 0.5)}});
    }
  }
  if (latencies.empty()) latencies = all;
  const guint64 taken = figures.captured, shown = figures.shown;
  nlohmann::json mem = nlohmann::json::array();
  for (const auto& [t, kib] : memory) mem.push_back({{"s", t}, {"rss_mib", kib / 1024.0}});
  nlohmann::json report = {
      {"source", sourceName},
      {"output", outputName},
      {"seconds", seconds},
      {"size", std::to_string(width) + "x" + std::to_string(height)},
      {"output_size", std::to_string(outWidth) + "x" + std::to_string(outHeight)},
      {"pose_model", model},
      {"frames", {{"taken", taken}, {"posed", figures.posed.load()}, {"rendered", figures.rendered.load()}, {"shown", shown},
                  {"dropped", taken - std::min(taken, shown)}}},
      {"fps", {{"taken", seconds > 0 ? taken / seconds : 0}, {"shown", seconds > 0 ? shown / seconds : 0}}},
      {"latency_ms", {{"median", percentile(latencies, 0.5)}, {"p95", percentile(latencies, 0.95)},
                      {"max", latencies.empty() ? 0 : *std::max_element(latencies.begin(), latencies.end())},
                      {"reported_min", live ? static_cast<double>(minLatency) / GST_MSECOND : 0.0}}},
      {"latency_windows", windows},
      {"memory", mem},
      {"loops", camera ? camera->loops() : 0},
      {"error", failure}};
  if (a.flag("--report")) {
    writeFileWhole(a.get("--report"), report.dump(1) + "\n", {a.get("--file"), out});
  }
  std::printf("%s: %.1f s, %llu frames taken (%.1f/s), %llu shown (%.1f/s), latency median %.0f ms, p95 %.0f ms "
              "(the pipeline reports %.0f ms)\n",
              outputName.c_str(), seconds, static_cast<unsigned long long>(taken), seconds > 0 ? taken / seconds : 0,
              static_cast<unsigned long long>(shown), seconds > 0 ? shown / seconds : 0, percentile(latencies, 0.5),
              percentile(latencies, 0.95), static_cast<double>(minLatency) / GST_MSECOND);
  if (!failure.empty()) throw PipelineFailure(failure);
  return 0;
}

const char* liveUsage() { return kLiveUsage; }
