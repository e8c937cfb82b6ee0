#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <memory>
#include <string>
#include <vector>

#include "target/calibration.h"

G_BEGIN_DECLS
#define AT_TYPE_UV_TEXTURE_FUSE (at_uv_texture_fuse_get_type())
G_DECLARE_FINAL_TYPE(GstUvTextureFuse, at_uv_texture_fuse, AT, UV_TEXTURE_FUSE, GstElement)
G_END_DECLS

namespace at {
struct BodyModel;
struct PosePrior;
class TargetBuilder;
}  // namespace at

struct AtUvTextureFuseSettings {
  std::string location;      // the profile folder written at EOS; empty: none
  int atlas_size = 1024;
  std::string model;         // empty: the default body model
  std::string calibration;   // TOML; frames take `cameras` in order
  std::string cameras;       // comma-separated camera names
  bool z_up = true;          // the calibration's world is Z-up (Pose2Sim)
  bool overlays = true;      // fit_<view>.jpg (needs an offscreen GL context)
  int keyframes = 0;         // 0: photos; N: a video, at most N keyframes
};

struct AtUvTextureFuseState {
  std::unique_ptr<at::BodyModel> model;
  std::unique_ptr<at::PosePrior> prior;
  std::unique_ptr<at::TargetBuilder> builder;
  std::vector<std::string> camera_names;
  std::vector<at::CalibratedCamera> cameras;  // the calibration's, Y-up
  GstVideoInfo video;
  guint64 frames = 0;
  bool warned_no_mask = false;
};

struct _GstUvTextureFuse {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  AtUvTextureFuseSettings* settings;
  AtUvTextureFuseState* state;
};
