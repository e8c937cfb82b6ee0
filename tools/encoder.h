// The H.264 encoder of `transfer` (and of the benchmarks that time it), in gst-launch syntax.
#pragma once

#include <algorithm>
#include <string>
#include <thread>

// x264's own thread count (one and a half a core) is for an encoder alone on the machine; in
// these pipelines the renderer's rasteriser threads, and the pose model's, use every core too,
// and on two cores the encoder's frame threads cost more than they win (more CPU, a slower run).
// It gets half the cores (docs/evaluation.md, "The encoder's threads").
inline std::string x264Encoder(const std::string& preset = "veryfast") {
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency() / 2);
  return "x264enc speed-preset=" + preset + " threads=" + std::to_string(threads);
}
