/**
 * SECTION:element-uvtexturefuse
 *
 * The target step as an element: photos of one person, or a video of them, in (video frames
 * carrying poseestimate's meta, with its person mask), the body fitted to each view (pose and
 * camera; a calibration's camera when given), the views fused into the body's UV texture. With
 * `keyframes` set the frames are a video: at most that many become views (lib/target/keyframes:
 * new views of the body, sharp frames) and the background is the median of the frames where the
 * person is not. At EOS it pushes the texture atlas as one RGB frame and, when `location` is set,
 * writes a target profile folder there (profile.json, texture.png, background.png,
 * fit_<view>.jpg) for skelretarget, smplposegen and smplrender's `target` property. Photos
 * without a person are skipped with a warning; a video's are counted and said once.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 multifilesrc location=photo%d.jpg index=0 stop-index=2 caps=image/jpeg,framerate=1/1 ! jpegdec ! videoconvert ! poseestimate tracking=false mask=matte ! uvtexturefuse location=me.target ! videoconvert ! pngenc ! filesink location=texture.png
 * gst-launch-1.0 filesrc location=turning.mp4 ! decodebin ! videoconvert ! poseestimate mask=matte ! uvtexturefuse keyframes=8 location=me.target ! fakesink
 * ]|
 */
#include "gstuvtexturefuse.h"

#include <opencv2/imgproc.hpp>

#include "body/model_file.h"
#include "bodyposestream.h"
#include "fit/pose_prior.h"
#include "common/text.h"
#include "posemeta.h"
#include "videoframe.h"
#include "render/gl_context.h"
#include "target/calibration.h"
#include "target/learned_inpaint.h"
#include "target/target_builder.h"

GST_DEBUG_CATEGORY_STATIC(uvtexturefuse_debug);
#define GST_CAT_DEFAULT uvtexturefuse_debug

enum { PROP_0, PROP_LOCATION, PROP_ATLAS_SIZE, PROP_MODEL, PROP_CALIBRATION, PROP_CAMERAS, PROP_CALIBRATION_UP, PROP_OVERLAYS, PROP_KEYFRAMES };
#define VIDEO_FORMATS "{ RGB, BGR, RGBA, BGRA, RGBx, BGRx }"

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE(VIDEO_FORMATS)));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("video/x-raw, format=RGB, width=(int)[64, 4096], height=(int)[64, 4096], framerate=(fraction)0/1"));

G_DEFINE_TYPE(GstUvTextureFuse, at_uv_texture_fuse, GST_TYPE_ELEMENT);

static gboolean start(GstUvTextureFuse* self) {
  const AtUvTextureFuseSettings& s = *self->settings;
  AtUvTextureFuseState& st = *self->state;
  const std::string path = s.model.empty() ? at_default_body_model_path() : s.model;
  try {
    st.model = std::make_unique<at::BodyModel>(at::loadAnyBodyModel(path));
    const char* env = g_getenv("ACTIONTRANSFER_PRIOR");
    const std::string prior = env ? env : AT_DEFAULT_PRIOR;
    st.prior.reset();
    if (g_file_test(prior.c_str(), G_FILE_TEST_EXISTS)) st.prior = std::make_unique<at::PosePrior>(at::loadPosePrior(prior));
    st.camera_names = at::splitList(s.cameras);
    st.cameras.clear();
    if (!s.calibration.empty()) {
      st.cameras = at::readCalibration(s.calibration);  // checked now, not at EOS
      if (s.z_up) at::calibrationToYUp(st.cameras);
      for (const auto& name : st.camera_names) at::calibratedCamera(st.cameras, name, s.calibration);
    }
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, READ, ("%s", e.what()), (nullptr));
    return FALSE;
  }
  at::TargetBuildOptions o;
  o.prior = st.prior.get();
  // The plate's hole filled by the learned completion where the build converted its network.
  const char* models = g_getenv("ACTIONTRANSFER_POSE_MODELS");
  o.inpaintModel = at::LearnedInpainter::fileIn(models ? models : AT_DEFAULT_POSE_MODELS);
  o.atlasSize = s.atlas_size;
  o.keyframes = std::max(1, s.keyframes);
  st.builder = std::make_unique<at::TargetBuilder>(*st.model, o);
  st.frames = 0;
  st.warned_no_mask = false;
  return TRUE;
}

static void stop(GstUvTextureFuse* self) {
  AtUvTextureFuseState& st = *self->state;
  st.builder.reset();
  st.model.reset();
  st.prior.reset();
  gst_video_info_init(&st.video);
}

static GstFlowReturn at_uv_texture_fuse_chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  auto* self = AT_UV_TEXTURE_FUSE(parent);
  AtUvTextureFuseState& st = *self->state;
  const AtUvTextureFuseSettings& s = *self->settings;
  const guint64 index = st.frames++;
  const AtPoseMeta* meta = at_buffer_get_pose_meta(buf);
  // A video's frames without the person are the builder's to count (one warning at the end).
  const bool counted = s.keyframes > 0 && meta && meta->pose;
  if (!counted && (!meta || !meta->pose || !meta->pose->found)) {
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("frame %" G_GUINT64_FORMAT ": no person (%s); skipped", index,
                                               meta ? "poseestimate found none" : "no poseestimate meta on the frame"),
                        (nullptr));
    gst_buffer_unref(buf);
    return GST_FLOW_OK;
  }
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &st.video, buf, GST_MAP_READ)) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("frame %" G_GUINT64_FORMAT ": cannot map the video frame", index), (nullptr));
    return GST_FLOW_ERROR;
  }
  at::TargetViewInput in;
  in.rgb = at_video_frame_rgb(frame).clone();  // kept past the unmap
  gst_video_frame_unmap(&frame);
  in.landmarks = *meta->pose;
  gst_buffer_unref(buf);
  if (in.landmarks.found && in.landmarks.mask.empty() && !st.warned_no_mask) {
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("no person mask on the frames (set poseestimate mask=matte or mask=blazepose); "
                                               "the background may reach the texture"), (nullptr));
    st.warned_no_mask = true;
  }
  // Photos: each frame a view, taking the next camera name; a video: every frame a candidate
  // keyframe of the first camera.
  const bool video = s.keyframes > 0;
  const int view = video ? 0 : st.builder->views();
  const std::string camera = view < static_cast<int>(st.camera_names.size()) ? st.camera_names[view] : "";
  if (video) {
    in.frame = static_cast<int>(index);
    in.name = (camera.empty() ? std::string("video") : camera) + "_f" + std::to_string(index);
    in.photo = "the video";
  } else {
    in.name = camera.empty() ? "view" + std::to_string(view) : camera;
    in.photo = "frame " + std::to_string(index);
  }
  try {
    if (!s.calibration.empty()) {
      if (view >= static_cast<int>(st.camera_names.size()))
        throw std::runtime_error("a calibration is set but `cameras` names no camera for this view");
      in.camera = at::calibratedCamera(st.cameras, camera, s.calibration).camera;
    }
    st.builder->addView(in);
  } catch (const std::exception& e) {
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("frame %" G_GUINT64_FORMAT ": %s; skipped", index, e.what()), (nullptr));
  }
  return GST_FLOW_OK;
}

/* At EOS: the profile, and the atlas as the stream's one frame. */
static gboolean finish(GstUvTextureFuse* self) {
  AtUvTextureFuseState& st = *self->state;
  const AtUvTextureFuseSettings& s = *self->settings;
  if (!st.builder || (st.builder->views() == 0 && (s.keyframes == 0 || st.frames == 0))) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("no usable photo of the target (%" G_GUINT64_FORMAT " frames)", st.frames), (nullptr));
    return FALSE;
  }
  at::TargetBuild b;
  std::unique_ptr<at::GlContext> context;
  try {
    if (s.overlays) {
      try {
        context = at::createGlContext(at::GlBackend::Auto);  // on the streaming thread, released here
      } catch (const std::exception& e) {
        GST_WARNING_OBJECT(self, "no fit overlays: %s", e.what());
      }
    }
    st.builder->setOverlayContext(context.get());  // for this call only
    b = st.builder->finish();
    st.builder->setOverlayContext(nullptr);
    context.reset();
    for (const auto& w : b.warnings) GST_ELEMENT_WARNING(self, STREAM, FAILED, ("%s", w.c_str()), (nullptr));
    if (!s.location.empty()) at::writeTarget(b, s.location);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("%s", e.what()), (nullptr));
    return FALSE;
  }
  GST_INFO_OBJECT(self, "%zu views, seen %.0f%%, with the mirrored fill %.0f%%", b.profile.views.size(), 100 * b.coverage,
                  100 * b.mirroredCoverage);
  for (const auto& note : b.keyframeNotes) GST_INFO_OBJECT(self, "%s", note.c_str());
  GST_INFO_OBJECT(self, "background: %s", b.backgroundSource.c_str());
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "RGB", "width", G_TYPE_INT, b.texture.cols,
                                      "height", G_TYPE_INT, b.texture.rows, "framerate", GST_TYPE_FRACTION, 0, 1, nullptr);
  gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
  GstVideoInfo info;
  gst_video_info_from_caps(&info, caps);
  gst_caps_unref(caps);
  GstSegment segment;
  gst_segment_init(&segment, GST_FORMAT_TIME);
  gst_pad_push_event(self->srcpad, gst_event_new_segment(&segment));
  GstBuffer* out = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&info), nullptr);
  GstVideoFrame frame;
  gst_video_frame_map(&frame, &info, out, GST_MAP_WRITE);
  const cv::Mat dst(b.texture.rows, b.texture.cols, CV_8UC3, GST_VIDEO_FRAME_PLANE_DATA(&frame, 0),
                    GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0));
  b.texture.copyTo(dst);
  gst_video_frame_unmap(&frame);
  GST_BUFFER_PTS(out) = 0;
  const GstFlowReturn ret = gst_pad_push(self->srcpad, out);
  return ret == GST_FLOW_OK || ret == GST_FLOW_EOS || ret == GST_FLOW_FLUSHING;
}

static gboolean at_uv_texture_fuse_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = AT_UV_TEXTURE_FUSE(parent);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps;
      gst_event_parse_caps(event, &caps);
      const gboolean ok = gst_video_info_from_caps(&self->state->video, caps);
      gst_event_unref(event);
      return ok;  // the output's caps are the atlas's, sent with it
    }
    case GST_EVENT_SEGMENT:
      gst_event_unref(event);  // our own segment goes with the atlas
      return TRUE;
    case GST_EVENT_EOS:
      if (!finish(self)) {
        gst_event_unref(event);
        return FALSE;
      }
      return gst_pad_push_event(self->srcpad, event);
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

static GstStateChangeReturn at_uv_texture_fuse_change_state(GstElement* element, GstStateChange transition) {
  auto* self = AT_UV_TEXTURE_FUSE(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED && !start(self)) return GST_STATE_CHANGE_FAILURE;
  const GstStateChangeReturn ret = GST_ELEMENT_CLASS(at_uv_texture_fuse_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) stop(self);
  return ret;
}

static void at_uv_texture_fuse_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_UV_TEXTURE_FUSE(object);
  AtUvTextureFuseSettings& s = *self->settings;
  auto text = [&] { return std::string(g_value_get_string(value) ? g_value_get_string(value) : ""); };
  switch (id) {
    case PROP_LOCATION: s.location = text(); break;
    case PROP_ATLAS_SIZE: s.atlas_size = g_value_get_int(value); break;
    case PROP_MODEL: s.model = text(); break;
    case PROP_CALIBRATION: {
      const std::string file = text();
      try {
        if (!file.empty()) at::readCalibration(file);  // a bad file is refused now
        s.calibration = file;
      } catch (const std::exception& e) {
        GST_WARNING_OBJECT(self, "%s: ignored", e.what());
        g_warning("uvtexturefuse: %s", e.what());
      }
      break;
    }
    case PROP_CAMERAS: s.cameras = text(); break;
    case PROP_CALIBRATION_UP: {
      const std::string up = text();
      if (up == "z" || up == "y") {
        s.z_up = up == "z";
      } else {
        GST_WARNING_OBJECT(self, "calibration-up '%s' is not y or z: ignored", up.c_str());
        g_warning("uvtexturefuse: calibration-up '%s' is not y or z", up.c_str());
      }
      break;
    }
    case PROP_OVERLAYS: s.overlays = g_value_get_boolean(value); break;
    case PROP_KEYFRAMES: s.keyframes = g_value_get_int(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_uv_texture_fuse_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_UV_TEXTURE_FUSE(object);
  const AtUvTextureFuseSettings& s = *self->settings;
  switch (id) {
    case PROP_LOCATION: g_value_set_string(value, s.location.c_str()); break;
    case PROP_ATLAS_SIZE: g_value_set_int(value, s.atlas_size); break;
    case PROP_MODEL: g_value_set_string(value, s.model.c_str()); break;
    case PROP_CALIBRATION: g_value_set_string(value, s.calibration.c_str()); break;
    case PROP_CAMERAS: g_value_set_string(value, s.cameras.c_str()); break;
    case PROP_CALIBRATION_UP: g_value_set_string(value, s.z_up ? "z" : "y"); break;
    case PROP_OVERLAYS: g_value_set_boolean(value, s.overlays); break;
    case PROP_KEYFRAMES: g_value_set_int(value, s.keyframes); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_uv_texture_fuse_finalize(GObject* object) {
  auto* self = AT_UV_TEXTURE_FUSE(object);
  delete self->state;
  delete self->settings;
  G_OBJECT_CLASS(at_uv_texture_fuse_parent_class)->finalize(object);
}

static void at_uv_texture_fuse_class_init(GstUvTextureFuseClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_uv_texture_fuse_set_property;
  gobject_class->get_property = at_uv_texture_fuse_get_property;
  gobject_class->finalize = at_uv_texture_fuse_finalize;
  element_class->change_state = at_uv_texture_fuse_change_state;
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(gobject_class, PROP_LOCATION,
      g_param_spec_string("location", "Profile folder", "Target profile folder written at EOS (empty: none)", "", flags));
  g_object_class_install_property(gobject_class, PROP_ATLAS_SIZE,
      g_param_spec_int("atlas-size", "Atlas size", "Texture side in texels", 64, 4096, 1024, flags));
  g_object_class_install_property(gobject_class, PROP_MODEL,
      g_param_spec_string("model", "Body model", "Body model file (empty: $ACTIONTRANSFER_MODEL or the built one)", "", flags));
  g_object_class_install_property(gobject_class, PROP_CALIBRATION,
      g_param_spec_string("calibration", "Calibration", "OpenCV/Pose2Sim TOML; the photos' cameras are named by `cameras`",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_CAMERAS,
      g_param_spec_string("cameras", "Cameras", "Comma-separated names of the photos' views, in order (calibration cameras)",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_CALIBRATION_UP,
      g_param_spec_string("calibration-up", "Calibration up axis",
                          "z: a Z-up lab (Pose2Sim), turned Y-up as its TRC is; y: already Y-up", "z", flags));
  g_object_class_install_property(gobject_class, PROP_OVERLAYS,
      g_param_spec_boolean("overlays", "Fit overlays", "Write fit_<view>.jpg into the profile (offscreen GL)", TRUE, flags));
  g_object_class_install_property(gobject_class, PROP_KEYFRAMES,
      g_param_spec_int("keyframes", "Keyframes",
                       "0: every frame is a photo of its own (at most 8); N: the frames are a video of the target, of which "
                       "at most N become views (new views of the body, sharp frames) and the background is their median",
                       0, at::kMaxKeyframes, 0, flags));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "UV texture fusion", "Filter/Converter/Video",
                                        "Photos of a person (with poseestimate's meta) -> body fit, UV texture atlas and a "
                                        "target profile",
                                        "actiontransfer");
  GST_DEBUG_CATEGORY_INIT(uvtexturefuse_debug, "uvtexturefuse", 0, "UV texture fusion");
}

static void at_uv_texture_fuse_init(GstUvTextureFuse* self) {
  self->settings = new AtUvTextureFuseSettings();
  self->state = new AtUvTextureFuseState();
  gst_video_info_init(&self->state->video);
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, at_uv_texture_fuse_chain);
  gst_pad_set_event_function(self->sinkpad, at_uv_texture_fuse_sink_event);
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
}
