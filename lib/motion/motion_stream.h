// Reading motion files (BVH, TRC, our JSON) into skeleton frames of a chosen layout, streaming:
// bytes go in as they arrive, frames come out as soon as they are complete.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "skeleton/skeleton.h"

namespace at {

enum class MotionFormat { Unknown, Bvh, Trc, Json };
// Recognises a format from the first bytes of a file.
MotionFormat detectMotionFormat(std::string_view firstBytes);
std::string_view motionFormatName(MotionFormat f);

// What to do with a rest pose (the CMU T-pose) that some files put at frame 0.
enum class RestFrame { Auto, Keep, Drop };
enum class UpAxis { Auto, Y, Z };

struct MotionReadOptions {
  const JointLayout* layout = nullptr;  // output layout; nullptr = smpl-24
  // Metres per file unit; 0 = decide: from the file's declared units (TRC), or for BVH the unit
  // (m, dm, cm, mm, inch, foot, CMU's 0.0564 m) that gives the rest skeleton a stature closest to
  // 1.7 m.
  double metresPerUnit = 0.0;
  // > 0: scale so that the rest skeleton's stature (floor to head top) is this many metres.
  double stature = 0.0;
  RestFrame restFrame = RestFrame::Auto;
  UpAxis up = UpAxis::Auto;  // auto: from where the head is relative to the feet
};

// Parses a unit name (m, dm, cm, mm, inch, ft, cmu) or a number of metres per unit; 0 for "auto".
// Throws std::invalid_argument.
double parseUnits(std::string_view text);

class MotionStream {
 public:
  virtual ~MotionStream() = default;
  virtual void feed(std::string_view bytes) = 0;
  // End of input; throws when the file was incomplete.
  virtual void finish() = 0;
  // True once the frame rate and the first frames' layout are known.
  virtual bool headerReady() const = 0;
  virtual double fps() const = 0;
  // Pops the next frame; false when none is ready yet (or the file is done).
  virtual bool next(Skeleton& out) = 0;
  // What the reader decided: units, scale, mapping, dropped rest frame. For debug logs.
  virtual std::string describe() const = 0;
  virtual SkeletonSpace space() const { return SkeletonSpace::World; }
  // Frames the file says it has (its header), less dropped rest frames; 0 when unknown.
  virtual long expectedFrames() const { return 0; }
};

// Throws std::invalid_argument for MotionFormat::Unknown.
std::unique_ptr<MotionStream> makeMotionStream(MotionFormat format, const MotionReadOptions& options,
                                               std::string sourceName);

// Whole-file convenience: detects the format, reads every frame. Throws InputError.
SkeletonSequence readMotionFile(const std::string& path, const MotionReadOptions& options = {});
// Reads one frame (0-based; negative counts from the end) of a motion file.
Skeleton readMotionFrame(const std::string& path, int frame, const MotionReadOptions& options = {});

}  // namespace at
