// Running the tool's pipelines so that none waits for ever: the bus is watched for errors,
// missing decoders, inputs without a video stream and streams that end without data, and every
// failure becomes one line that names the file and what is wrong (PipelineFailure). A stall
// watchdog (no data for ACTIONTRANSFER_STALL_SECONDS since the start or the last frame, prerolling
// included) is the last resort.
#pragma once

#include <gst/gst.h>

#include <opencv2/core.hpp>

#include <chrono>
#include <memory>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

// A failure of a pipeline, said in one line for the user ("cam03.mp4: no decoder for ...").
struct PipelineFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The Debian package that holds a GStreamer element the tool uses ("" when not known). The table
// is checked against dpkg by scripts/check-packages.
std::string debianPackageOfElement(const std::string& element);

// gst_parse_launch that fails whole: a missing element is named with its Debian package.
// Elements named "input", "decode", "mux" and "output" tell PipelineWatch which file a message is
// about.
GstElement* launchPipeline(const std::string& line);

// What a pipeline reads and writes, for the messages.
struct PipelineFiles {
  std::string input;   // read by the element named "input" (and decoded by "decode")
  std::string output;  // written by the element named "output" (muxed by "mux"); may be empty
};

// Seconds without data after which a pipeline is given up
// (ACTIONTRANSFER_STALL_SECONDS, default 60).
double stallSeconds();

class PipelineWatch {
 public:
  PipelineWatch(GstElement* pipeline, PipelineFiles files);
  ~PipelineWatch();
  PipelineWatch(const PipelineWatch&) = delete;
  PipelineWatch& operator=(const PipelineWatch&) = delete;
  // Handles the bus's messages for up to `wait`; true once the pipeline reached EOS. Throws
  // PipelineFailure on an error, a missing video decoder, no video stream, or a stall.
  bool poll(GstClockTime wait);
  // Data came out (a frame rendered or pulled): the stall clock starts again.
  void progressed() { last_ = std::chrono::steady_clock::now(); }

 private:
  void handle(GstMessage* msg);
  [[noreturn]] void fail(const std::string& what) const;
  bool isInput(GstObject* src) const;
  bool isOutput(GstObject* src) const;
  GstElement* pipeline_;
  GstBus* bus_;
  PipelineFiles files_;
  GstElement* input_ = nullptr;   // filesrc (or any source) named "input"
  GstElement* decode_ = nullptr;  // decodebin named "decode"
  GstElement* mux_ = nullptr;
  GstElement* output_ = nullptr;
  std::chrono::steady_clock::time_point last_;
  double stallLimit_;  // stallSeconds(), read once
  bool eos_ = false;
};

// Plays `pipeline` to EOS, calling `tick` about twice a second; `frames` (counted by the caller's
// probe) shows progress to the stall watchdog and must be non-zero at EOS. Throws PipelineFailure.
// Leaves the pipeline in NULL.
void runPipeline(GstElement* pipeline, const PipelineFiles& files, const guint64& frames,
                 const std::function<void()>& tick = {});

// Throws PipelineFailure, naming both, when `output` is the same file as one of `inputs` (the
// same inode, or the same path once links are resolved): writing it would destroy the input.
// Empty names are skipped. For a pattern (frame_%04d.png) every input is compared with the pattern's
// frame files by name.
void refuseOutputOverInputs(const std::string& output, const std::vector<std::string>& inputs);

// Throws PipelineFailure when one of `inputs` lies inside `folder`, an output folder that is
// replaced whole (a target profile): the input would go with the old folder.
void refuseInputsInsideFolder(const std::string& folder, const std::vector<std::string>& inputs);

// Removes the temporary names of every OutputFile not yet committed: for an exit that runs no
// destructors (a usage error).
void discardUnfinishedOutputs();

// An output file written under a temporary name beside it (NAME.part) and renamed when complete,
// so that a failed or killed run never leaves a file that looks finished. Devices and pipes
// (/dev/null, /dev/stdout, anything under /dev/ or /proc/) are written directly. A PNG pattern (frame_%04d.png) is written into a
// hidden folder beside it (.frame__04d.png.part/) and its frames moved into place when complete.
class OutputFile {
 public:
  // Checks at once that the place can be written and is none of `inputs` (throws PipelineFailure
  // naming it).
  OutputFile(std::string path, const std::vector<std::string>& inputs);
  ~OutputFile();  // not committed: removes what was written
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  const std::string& writePath() const { return write_; }  // where the pipeline writes
  void commit();                                            // the run succeeded
  void discard();                                           // what was written removed, not committed
 private:
  std::string path_, write_, partFolder_;
  bool committed_ = false, pattern_ = false;
};

// `bytes` written to `path` through an OutputFile (a temporary name, renamed when complete),
// after refusing an input's name; throws PipelineFailure naming the file.
void writeFileWhole(const std::string& path, const std::string& bytes, const std::vector<std::string>& inputs);
// An image encoded by its name's extension (.png, .jpg) and written as writeFileWhole does.
void writeImageFile(const std::string& path, const cv::Mat& image, const std::vector<std::string>& inputs);

// An output folder (a target profile) written as NAME.part beside it and put in place when
// complete, replacing an older one only then.
class OutputFolder {
 public:
  // Checks at once that it can be made and is none of `inputs`.
  OutputFolder(std::string path, const std::vector<std::string>& inputs);
  ~OutputFolder();                          // not committed: removes the partial folder
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  const std::string& writePath() const { return write_; }
  void commit();
  void discard();  // the partial folder removed, not committed

 private:
  std::string path_, write_;
  bool committed_ = false;
};

// The progress line: on a terminal rewritten in place ("\r" and clear to the end of the line),
// elsewhere (a log, a pipe) a line at every 10% (or every 10 s when the length is unknown).
class Progress {
 public:
  Progress();
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  // `text` is the line; `fraction` in 0..1, or < 0 when unknown.
  void update(const std::string& text, double fraction);
  void finish();  // ends the line (before a result, an error or a warning)
 private:
  bool terminal_;
  bool open_ = false;
  int lastDecile_ = -1;
  std::chrono::steady_clock::time_point lastLine_;
};

// Warnings and errors end an open progress line first, so they start on a line of their own.
void printWarning(const std::string& what);
void endProgressLine();

// A pipeline ending in an appsink, pulled frame by frame (so two run side by side, in step). The
// bus is watched while waiting, so an error, a missing decoder or a stall ends it with a message
// naming `file`.
class FramePuller {
 public:
  FramePuller(const std::string& line, const std::string& file);
  ~FramePuller();
  FramePuller(const FramePuller&) = delete;
  FramePuller& operator=(const FramePuller&) = delete;
  // The next frame (a copy; 3 or 4 channels as the caps say); false at the end. `inspect` sees
  // the buffer first (its metas). Throws PipelineFailure on errors.
  bool pull(cv::Mat& out, const std::function<void(GstBuffer*)>& inspect = {});
  // The next sample of any kind, handed to `use` (which must not keep it); false at the end.
  bool pullSample(const std::function<void(GstSample*)>& use);

 private:
  GstElement* pipeline_;
  GstElement* sink_;
  std::unique_ptr<PipelineWatch> watch_;
};
