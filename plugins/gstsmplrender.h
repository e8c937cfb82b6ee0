#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <memory>
#include <optional>
#include <string>

#include "body/body_model.h"
#include "common/camera.h"
#include "render/gl_context.h"
#include "processing_latency.h"
#include "render/mesh_renderer.h"

G_BEGIN_DECLS
#define AT_TYPE_SMPL_RENDER (at_smpl_render_get_type())
G_DECLARE_FINAL_TYPE(GstSmplRender, at_smpl_render, AT, SMPL_RENDER, GstElement)
G_END_DECLS

struct AtSmplRenderSettings {
  at::GlBackend backend = at::GlBackend::Auto;
  at::RenderMode mode = at::RenderMode::Texture;
  std::string model;       // body model file; empty: ACTIONTRANSFER_MODEL or the built one
  std::string texture;     // UV atlas image; empty: the part-colour checker atlas
  std::string background = "transparent";
  bool background_set = false;  // set by the user: the target's plate does not replace it
  std::string intrinsics;  // "fx,fy,cx,cy"; empty: from camera-fov
  std::string extrinsics;  // "rx,ry,rz,tx,ty,tz"; empty: in front of the first frame's body
  double fov = 40.0;
  bool follow = true;       // the default camera slides with the body
  at::Antialias antialias = at::Antialias::Edge;
  int samples = 4;
  double depth_near = 0.0, depth_far = 0.0;  // 0: around the first frame's body
  std::string target;      // a target profile folder: texture, background plate, main camera
  bool view_dependent = true;  // appearance=views: the target's views blended by direction
};

/* Everything that lives from READY->PAUSED to PAUSED->READY; the GL part only on the streaming
 * thread, from the first frame to EOS. */
struct AtSmplRenderState {
  std::unique_ptr<at::BodyModel> model;
  cv::Mat atlas;
  std::vector<at::AppearanceView> appearance_views;  // the target's, when appearance=views
  at::Background background;
  std::unique_ptr<at::GlContext> context;
  std::unique_ptr<at::MeshRenderer> renderer;
  std::optional<at::Camera> target_camera;   // the target profile's main camera
  std::vector<float> surface_offsets;        // the target profile's clothing and hair
  std::optional<at::Camera> camera;          // chosen at the first frame
  std::optional<at::FollowingCamera> follower;
  at::Camera view;                            // this frame's
  GstClockTime last_pts = GST_CLOCK_TIME_NONE;
  at::RenderSettings render;
  int shapes = 0;
  bool have_pose_caps = false;
  gint in_fps_n = 0, in_fps_d = 1;
  GstVideoInfo video;
  at::YuvMatrix yuv;  // for I420 output: the caps' colour matrix
  bool have_video = false;
  GstBufferPool* pool = nullptr;
  gint64 next_frame = -1;  // index of the next output frame at the output rate; -1: from the next input
  guint64 frames_in = 0, frames_out = 0;
  gdouble render_seconds = 0;
};

struct _GstSmplRender {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  AtSmplRenderSettings* settings;
  AtSmplRenderState* state;
  ProcessingLatency* latency;  // the time a frame takes to draw and read back, for the LATENCY query
};
