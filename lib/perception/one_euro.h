// The One-Euro filter (Casiez, Roussel, Vogel, CHI 2012): a low-pass filter whose cutoff rises
// with speed, so still landmarks stop jittering while fast ones do not lag.
#pragma once

#include <cmath>

namespace at {

struct OneEuroSettings {
  double minCutoff = 1.0;   // Hz: the cutoff at rest (lower: smoother when still)
  double beta = 0.0;        // how fast the cutoff rises with speed (higher: less lag)
  double derivativeCutoff = 1.0;
};

class OneEuroFilter {
 public:
  explicit OneEuroFilter(OneEuroSettings s = {}) : s_(s) {}
  // `scale` divides the speed before beta applies (e.g. the person's size in pixels), so one
  // setting works at any resolution.
  double filter(double x, double seconds, double scale = 1.0) {
    if (!started_) {
      started_ = true;
      previous_ = x;
      derivative_ = 0;
      time_ = seconds;
      return x;
    }
    const double dt = seconds - time_;
    time_ = seconds;
    if (dt <= 0) return previous_;
    const double d = (x - previous_) / dt;
    derivative_ += alpha(s_.derivativeCutoff, dt) * (d - derivative_);
    const double cutoff = s_.minCutoff + s_.beta * std::abs(derivative_) / (scale > 0 ? scale : 1.0);
    previous_ += alpha(cutoff, dt) * (x - previous_);
    return previous_;
  }
  void reset() { started_ = false; }

 private:
  static double alpha(double cutoff, double dt) {
    const double tau = 1.0 / (2 * M_PI * cutoff);
    return 1.0 / (1.0 + tau / dt);
  }
  OneEuroSettings s_;
  bool started_ = false;
  double previous_ = 0, derivative_ = 0, time_ = 0;
};

}  // namespace at
