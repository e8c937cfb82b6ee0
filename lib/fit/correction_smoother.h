// A two-sided smoothing of per-frame pose corrections (fit/silhouette_pose.h), for a motion that is
// refined as it streams: each frame's refinement follows its own masks, whose outlines jitter by a
// pixel or two from frame to frame, and the correction picks that up as the joints' acceleration.
// Frame i's correction is the Gaussian-weighted mean of the corrections within `radius` frames
// either side, once frame i + radius is in: a fixed lag, so any length streams. A frame without
// a correction (not refined, or a gap) ends a run, and nothing is averaged across it.
#pragma once

#include <cmath>
#include <deque>
#include <optional>
#include <utility>

#include "fit/silhouette_pose.h"

namespace at {

template <typename Payload>
class CorrectionSmoother {
 public:
  explicit CorrectionSmoother(int radius) : radius_(radius < 0 ? 0 : radius) {}

  // The next frame: its correction (none: not refined) and what goes out with it.
  void push(std::optional<PoseCorrection> correction, Payload payload) {
    frames_.push_back({std::move(correction), std::move(payload)});
  }
  // Whether the oldest frame waiting has all it needs (`radius` frames after it, or the end).
  bool ready(bool ended) const {
    return static_cast<int>(frames_.size()) > index_ && (ended || static_cast<int>(frames_.size()) > index_ + radius_);
  }
  // The oldest frame waiting, with its smoothed correction (none where it had none).
  std::pair<std::optional<PoseCorrection>, Payload> pop() {
    std::optional<PoseCorrection> smoothed;
    if (frames_[index_].correction) smoothed = smoothedAt(index_);
    std::pair<std::optional<PoseCorrection>, Payload> out{smoothed, std::move(frames_[index_].payload)};
    ++index_;
    while (index_ > radius_) frames_.pop_front(), --index_;  // the past a later frame still needs
    return out;
  }

 private:
  struct Frame {
    std::optional<PoseCorrection> correction;
    Payload payload;
  };

  PoseCorrection smoothedAt(int centre) const {
    if (radius_ == 0) return *frames_[centre].correction;
    const double sigma = 0.5 * radius_;
    PoseCorrection sum;
    for (auto& r : sum.rotation) r.setZero();
    double weights = 0;
    const auto add = [&](int i) {
      const double w = std::exp(-0.5 * (i - centre) * (i - centre) / (sigma * sigma));
      const PoseCorrection& c = *frames_[i].correction;
      for (size_t j = 0; j < sum.rotation.size(); ++j) sum.rotation[j] += w * c.rotation[j];
      sum.translation += w * c.translation;
      weights += w;
    };
    add(centre);
    for (int i = centre - 1; i >= 0 && i >= centre - radius_ && frames_[i].correction; --i) add(i);
    for (int i = centre + 1; i < static_cast<int>(frames_.size()) && i <= centre + radius_ && frames_[i].correction; ++i) add(i);
    for (auto& r : sum.rotation) r /= weights;
    sum.translation /= weights;
    return sum;
  }

  int radius_;
  std::deque<Frame> frames_;
  int index_ = 0;  // the oldest frame not yet popped
};

}  // namespace at
