/**
 * SECTION:element-smplrender
 *
 * Renders body-model poses (application/x-body-pose) into video: the posed body, skinned on the
 * GPU, textured from a UV atlas (or coloured by part, IUV, normals, depth, a mask), drawn offscreen
 * through its own EGL or OSMesa context, over a transparent, coloured or picture background.
 * Width, height and frame rate come from downstream (default 640x480 at the poses' rate); poses
 * are sampled at the output rate. RGBA, RGBx and BGRA, or I420 for an encoder (only the body's
 * box converted each frame, in the colour matrix the caps say). The default camera stands in
 * front of the first frame's body and shows all of it.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=131_01.bvh ! motionparse ! skelretarget target-model=default ! smplposegen ! smplrender ! video/x-raw,width=1280,height=720,framerate=30/1 ! videoconvert ! x264enc ! mp4mux ! filesink location=walk.mp4
 * ]|
 */
#include "gstsmplrender.h"

#include <chrono>

#include "render/body_framing.h"
#include "body/model_file.h"
#include "bodyposestream.h"
#include "rate_preference.h"
#include "common/error.h"
#include "target/target_profile.h"

GST_DEBUG_CATEGORY_STATIC(smplrender_debug);
#define GST_CAT_DEFAULT smplrender_debug

enum {
  PROP_0, PROP_BACKEND, PROP_MODE, PROP_MODEL, PROP_TEXTURE, PROP_BACKGROUND, PROP_INTRINSICS, PROP_EXTRINSICS,
  PROP_CAMERA_FOV, PROP_FOLLOW, PROP_ANTIALIAS, PROP_SAMPLES, PROP_DEPTH_NEAR, PROP_DEPTH_FAR, PROP_TARGET, PROP_APPEARANCE
};
#define DEFAULT_WIDTH 640
#define DEFAULT_HEIGHT 480
#define DEFAULT_FPS_N 30
#define DEFAULT_CAMERA_FOV 40.0
#define DEFAULT_SAMPLES 4

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(AT_BODY_POSE_CAPS));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("video/x-raw, format=(string){ RGBA, RGBx, BGRA, I420 }, width=(int)[1,8192], height=(int)[1,8192], "
                    "framerate=(fraction)[0/1,MAX]"));

G_DEFINE_TYPE(GstSmplRender, at_smpl_render, GST_TYPE_ELEMENT);

static GType at_gl_backend_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::GlBackend::Auto), "EGL, else OSMesa", "auto"},
      {static_cast<gint>(at::GlBackend::Egl), "EGL (Mesa surfaceless or a device)", "egl"},
      {static_cast<gint>(at::GlBackend::OSMesa), "OSMesa (software)", "osmesa"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtGlBackend", values));
  return type;
}

static GType at_render_mode_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::RenderMode::Texture), "Textured from the UV atlas", "texture"},
      {static_cast<gint>(at::RenderMode::Parts), "Body-part colours", "parts"},
      {static_cast<gint>(at::RenderMode::Iuv), "Part index + 1, U, V (DensePose IUV)", "iuv"},
      {static_cast<gint>(at::RenderMode::Normals), "Camera-space normals", "normals"},
      {static_cast<gint>(at::RenderMode::Depth), "Depth, near white", "depth"},
      {static_cast<gint>(at::RenderMode::Mask), "Person mask", "mask"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtRenderMode", values));
  return type;
}

enum { APPEARANCE_FUSED, APPEARANCE_VIEWS };
static GType at_appearance_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {APPEARANCE_FUSED, "The target's fused texture, the same from every direction", "fused"},
      {APPEARANCE_VIEWS, "Each texel from the target's views that saw it from nearest the camera's direction, over the "
                         "fused texture (which a one-photo target has alone)", "views"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtAppearance", values));
  return type;
}

static GType at_antialias_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::Antialias::None), "None: each pixel is the body's or not", "none"},
      {static_cast<gint>(at::Antialias::Edge),
       "The outline's pixels blended with what is behind by how far a smoothed outline covers them (a few percent of "
       "a CPU render's cost; mode=mask multisamples)",
       "edge"},
      {static_cast<gint>(at::Antialias::Multisample),
       "Multisampling with samples: also where the body passes in front of itself (a third of a CPU render's cost)",
       "multisample"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtAntialias", values));
  return type;
}

/* GL objects and the context go together, on the thread that calls this. */
static void release_gl(GstSmplRender* self, const char* why) {
  AtSmplRenderState& st = *self->state;
  if (!st.context) return;
  GST_DEBUG_OBJECT(self, "releasing the GL context (%s)", why);
  st.renderer.reset();
  st.context.reset();
}

static void reset_timeline(GstSmplRender* self, const char* why) {
  GST_DEBUG_OBJECT(self, "reset (%s)", why);
  self->state->next_frame = -1;
  self->state->last_pts = GST_CLOCK_TIME_NONE;  // the following camera jumps to the body
}

static gboolean start(GstSmplRender* self) {
  AtSmplRenderState& st = *self->state;
  const AtSmplRenderSettings& s = *self->settings;
  const std::string path = s.model.empty() ? at_default_body_model_path() : s.model;
  try {
    st.model.reset(new at::BodyModel(at::loadAnyBodyModel(path)));
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("%s", e.what()), ("body model %s", path.c_str()));
    return FALSE;
  }
  try {
    st.atlas = s.texture.empty() ? cv::Mat() : at::loadRgbaImage(s.texture);
    st.background = at::parseBackground(s.background);
    st.target_camera.reset();
    st.surface_offsets.clear();
    st.appearance_views.clear();
    if (!s.target.empty()) {
      /* The target's texture, plate and main camera, unless properties say otherwise. */
      const at::TargetProfile p = at::loadTargetProfile(s.target);
      if (s.texture.empty()) st.atlas = at::loadRgbaImage(s.target + "/" + p.texture);
      /* The views go with the target's own texture, not with another one a property gives. */
      if (s.texture.empty() && s.view_dependent) st.appearance_views = at::loadAppearanceViews(p, s.target, st.atlas.size());
      GST_INFO_OBJECT(self, "%zu appearance views", st.appearance_views.size());
      if (!s.background_set) st.background = at::parseBackground(s.target + "/" + p.background);
      st.target_camera = p.views[p.mainView].camera;
      if (!p.surfaceOffsets.empty() && static_cast<int>(p.surfaceOffsets.size()) != st.model->skinVertices)
        throw at::InputError(s.target + "/profile.json", 0,
                             "surface_offsets_mm has " + std::to_string(p.surfaceOffsets.size()) + " values, the body model " +
                                 st.model->name + " " + std::to_string(st.model->skinVertices) + " skin vertices (made with another model?)");
      st.surface_offsets = p.surfaceOffsets;
    }
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, READ, ("%s", e.what()), (nullptr));
    return FALSE;
  }
  st.camera.reset();
  st.frames_in = st.frames_out = 0;
  st.render_seconds = 0;
  st.next_frame = -1;
  return TRUE;
}

static void stop(GstSmplRender* self) {
  AtSmplRenderState& st = *self->state;
  release_gl(self, "stop");
  if (st.pool) {
    gst_buffer_pool_set_active(st.pool, FALSE);
    gst_object_unref(st.pool);
    st.pool = nullptr;
  }
  st.model.reset();
  st.camera.reset();
  st.follower.reset();
  st.have_video = false;
  st.have_pose_caps = false;
}

/* Output caps: what downstream takes, fixated near 640x480 at the poses' rate, RGBA first. */
static gboolean negotiate(GstSmplRender* self) {
  AtSmplRenderState& st = *self->state;
  GstCaps* templ = gst_pad_get_pad_template_caps(self->srcpad);
  GstCaps* caps = gst_pad_peer_query_caps(self->srcpad, templ);
  gst_caps_unref(templ);
  if (gst_caps_is_empty(caps)) {
    gst_caps_unref(caps);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("downstream takes no RGBA, RGBx, BGRA or I420 video"), (nullptr));
    return FALSE;
  }
  caps = gst_caps_truncate(caps);
  caps = gst_caps_make_writable(caps);
  GstStructure* s = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_int(s, "width", st.target_camera ? st.target_camera->width : DEFAULT_WIDTH);
  gst_structure_fixate_field_nearest_int(s, "height", st.target_camera ? st.target_camera->height : DEFAULT_HEIGHT);
  const bool rated = st.in_fps_n > 0;
  gst_structure_fixate_field_nearest_fraction(s, "framerate", rated ? st.in_fps_n : DEFAULT_FPS_N, rated ? st.in_fps_d : 1);
  gst_structure_fixate_field_string(s, "format", "RGBA");
  caps = gst_caps_fixate(caps);
  GstVideoInfo info;
  if (!gst_video_info_from_caps(&info, caps)) {
    gst_caps_unref(caps);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("unusable output caps"), (nullptr));
    return FALSE;
  }
  if (GST_VIDEO_INFO_FORMAT(&info) == GST_VIDEO_FORMAT_I420) {
    if (st.render.mode == at::RenderMode::Iuv || st.render.mode == at::RenderMode::Depth) {
      gst_caps_unref(caps);
      GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                        ("mode=%s gives values, not a picture: it needs RGBA, RGBx or BGRA, not I420", at::renderModeName(st.render.mode)),
                        (nullptr));
      return FALSE;
    }
    // Each chroma sample is its 2x2 pixels' mean (at::rgbaToI420): centred, as in JPEG.
    if (!gst_structure_has_field(gst_caps_get_structure(caps, 0), "chroma-site")) info.chroma_site = GST_VIDEO_CHROMA_SITE_JPEG;
    // The colour matrix said in the caps (the size's default where downstream left it open),
    // so that the encoder marks the stream with the matrix its pixels were made with.
    gst_caps_unref(caps);
    caps = gst_video_info_to_caps(&info);
    gdouble kr = 0.299, kb = 0.114;
    if (!gst_video_color_matrix_get_Kr_Kb(info.colorimetry.matrix, &kr, &kb)) kr = 0.299, kb = 0.114;
    st.yuv = at::YuvMatrix{kr, kb, info.colorimetry.range == GST_VIDEO_COLOR_RANGE_0_255};
  }
  GST_INFO_OBJECT(self, "output %" GST_PTR_FORMAT, caps);
  if (!gst_pad_push_event(self->srcpad, gst_event_new_caps(caps))) {
    gst_caps_unref(caps);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("downstream refused %dx%d video", info.width, info.height), (nullptr));
    return FALSE;
  }
  /* A buffer pool: downstream's if it offers one, else our own video pool. */
  GstQuery* query = gst_query_new_allocation(caps, TRUE);
  GstBufferPool* pool = nullptr;
  guint size = static_cast<guint>(info.size), min = 2, max = 0;
  if (gst_pad_peer_query(self->srcpad, query) && gst_query_get_n_allocation_pools(query) > 0)
    gst_query_parse_nth_allocation_pool(query, 0, &pool, &size, &min, &max);
  if (!pool) pool = gst_video_buffer_pool_new();
  size = std::max(size, static_cast<guint>(info.size));
  GstStructure* config = gst_buffer_pool_get_config(pool);
  gst_buffer_pool_config_set_params(config, caps, size, min, max);
  if (gst_query_find_allocation_meta(query, GST_VIDEO_META_API_TYPE, nullptr))
    gst_buffer_pool_config_add_option(config, GST_BUFFER_POOL_OPTION_VIDEO_META);
  if (!gst_buffer_pool_set_config(pool, config)) {
    config = gst_buffer_pool_get_config(pool);  // the pool's own suggestion
    gst_buffer_pool_set_config(pool, config);
  }
  gst_query_unref(query);
  gst_caps_unref(caps);
  if (st.pool) {
    gst_buffer_pool_set_active(st.pool, FALSE);
    gst_object_unref(st.pool);
  }
  st.pool = pool;
  if (!gst_buffer_pool_set_active(pool, TRUE)) {
    GST_ELEMENT_ERROR(self, RESOURCE, NO_SPACE_LEFT, ("cannot allocate %dx%d frames", info.width, info.height), (nullptr));
    return FALSE;
  }
  if (st.have_video && (info.width != st.video.width || info.height != st.video.height)) st.camera.reset();
  st.video = info;
  st.have_video = true;
  return TRUE;
}

/* The GL context is made on the streaming thread, at the first frame. */
static gboolean ensure_renderer(GstSmplRender* self, const std::vector<double>& shape) {
  AtSmplRenderState& st = *self->state;
  try {
    if (!st.renderer) {
      st.context = at::createGlContext(self->settings->backend);
      GST_INFO_OBJECT(self, "%s", st.context->description().c_str());
      st.renderer.reset(new at::MeshRenderer(*st.context, *st.model, shape));
      if (!st.atlas.empty()) st.renderer->setAtlas(st.atlas);
      st.renderer->setAppearanceViews(st.appearance_views);
      st.renderer->setBackground(st.background);
      st.renderer->setSurfaceOffsets(st.surface_offsets);
    }
    st.renderer->setShape(shape);
  } catch (const std::exception& e) {
    st.renderer.reset();
    st.context.reset();
    GST_ELEMENT_ERROR(self, LIBRARY, INIT, ("%s", e.what()), ("backend=%s", at::glBackendName(self->settings->backend)));
    return FALSE;
  }
  return TRUE;
}

/* Camera and depth range, fixed at the first frame unless the properties give them. */
static void choose_camera(GstSmplRender* self, const AtBodyPoseFrame& f) {
  AtSmplRenderState& st = *self->state;
  const AtSmplRenderSettings& s = *self->settings;
  const at::PosedSkeleton posed = at::forwardKinematics(*st.model, st.renderer->restJoints(), f.rotations, f.translation);
  const at::Vertices skin = at::skin(*st.model, st.renderer->shapedVertices(), st.renderer->restJoints(), posed, f.rotations);
  at::Camera c = at::cameraFramingBody(st.video.width, st.video.height, skin, at::bodyFacing(f.rotations), s.fov);
  if (st.target_camera) {
    /* The target's photo camera, its intrinsics scaled to the negotiated frame. */
    c = at::resizedCamera(*st.target_camera, st.video.width, st.video.height);
  }
  if (!s.intrinsics.empty()) c.K = at::parseIntrinsics(s.intrinsics);  // validated when set
  if (!s.extrinsics.empty()) at::parseExtrinsics(s.extrinsics, c.R, c.t);
  st.camera = c;
  st.view = c;
  st.follower.reset();
  if (s.follow && s.extrinsics.empty() && !st.target_camera) st.follower.emplace(c, f.joints[0]);
  const double z = c.toCamera(posed.joints[0]).z();
  st.render.depthNear = s.depth_near > 0 ? s.depth_near : std::max(0.05, z - 1.0);
  st.render.depthFar = s.depth_far > 0 ? s.depth_far : z + 1.0;
  GST_INFO_OBJECT(self, "camera at (%.2f, %.2f, %.2f) m, focal %.1f px, depth %.2f..%.2f m", c.centre().x(),
                  c.centre().y(), c.centre().z(), c.K(0, 0), st.render.depthNear, st.render.depthFar);
}

static GstFlowReturn render_and_push(GstSmplRender* self, const AtBodyPoseFrame& f, GstClockTime pts,
                                     GstClockTime duration) {
  AtSmplRenderState& st = *self->state;
  const gint64 started = g_get_monotonic_time();
  GstBuffer* out = nullptr;
  GstFlowReturn ret = gst_buffer_pool_acquire_buffer(st.pool, &out, nullptr);
  if (ret != GST_FLOW_OK) return ret;
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &st.video, out, GST_MAP_WRITE)) {
    gst_buffer_unref(out);
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("cannot map an output frame"), (nullptr));
    return GST_FLOW_ERROR;
  }
  const auto order = GST_VIDEO_INFO_FORMAT(&st.video) == GST_VIDEO_FORMAT_BGRA ? at::PixelOrder::BGRA : at::PixelOrder::RGBA;
  const auto t0 = std::chrono::steady_clock::now();
  auto plane = [&](int k) { return static_cast<std::uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&frame, k)); };
  auto stride = [&](int k) { return static_cast<std::size_t>(GST_VIDEO_FRAME_PLANE_STRIDE(&frame, k)); };
  try {
    if (GST_VIDEO_INFO_FORMAT(&st.video) == GST_VIDEO_FORMAT_I420)
      st.renderer->renderI420(f.rotations, f.translation, st.view, st.render, st.yuv,
                              at::I420Planes{plane(0), plane(1), plane(2), stride(0), stride(1), stride(2)});
    else
      st.renderer->render(f.rotations, f.translation, st.view, st.render, order, plane(0), stride(0));
  } catch (const std::exception& e) {
    gst_video_frame_unmap(&frame);
    gst_buffer_unref(out);
    GST_ELEMENT_ERROR(self, LIBRARY, FAILED, ("frame %" G_GUINT64_FORMAT ": %s", st.frames_in, e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }
  st.render_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  gst_video_frame_unmap(&frame);
  GST_BUFFER_PTS(out) = pts;
  GST_BUFFER_DTS(out) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(out) = duration;
  GST_BUFFER_OFFSET(out) = st.frames_out;
  st.frames_out++;
  if (self->latency->record(static_cast<GstClockTime>(g_get_monotonic_time() - started) * GST_USECOND)) {
    GST_DEBUG_OBJECT(self, "latency now %" GST_TIME_FORMAT, GST_TIME_ARGS(self->latency->reported()));
    gst_element_post_message(GST_ELEMENT(self), gst_message_new_latency(GST_OBJECT(self)));
  }
  return gst_pad_push(self->srcpad, out);
}

/* Upstream is told the frame rate asked of us (rate_preference.h): a motion file is then read at
 * the rate drawn, and no pose is retargeted and fitted only to be dropped here. */
static gboolean at_smpl_render_sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  if (GST_QUERY_TYPE(query) == GST_QUERY_CAPS) return at_answer_caps_query_with_downstream_rate(pad, AT_SMPL_RENDER(parent)->srcpad, query);
  return gst_pad_query_default(pad, parent, query);
}

static gboolean at_smpl_render_src_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY) return AT_SMPL_RENDER(parent)->latency->answer(pad, parent, query);
  return gst_pad_query_default(pad, parent, query);
}

static GstFlowReturn at_smpl_render_chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  auto* self = AT_SMPL_RENDER(parent);
  AtSmplRenderState& st = *self->state;
  if (!st.model || !st.have_pose_caps) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("no body-pose caps before the first buffer"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  if (!st.have_video || gst_pad_check_reconfigure(self->srcpad)) {
    if (!negotiate(self)) {
      gst_buffer_unref(buf);
      return GST_FLOW_NOT_NEGOTIATED;
    }
  }
  AtBodyPoseFrame f;
  if (!at_body_pose_from_buffer(buf, st.shapes, f)) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                      ("frame %" G_GUINT64_FORMAT ": not a body pose of %d shape parameters, or not finite", st.frames_in,
                       st.shapes),
                      (nullptr));
    return GST_FLOW_ERROR;
  }
  if (static_cast<int>(f.shape.size()) != static_cast<int>(st.model->shapeParameters.size())) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                      ("the poses carry %d shape parameters, the body model %s has %zu", st.shapes, st.model->name.c_str(),
                       st.model->shapeParameters.size()),
                      ("render with the model the poses were made for (model=...)"));
    return GST_FLOW_ERROR;
  }
  if (GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_DISCONT) && st.frames_in > 0) reset_timeline(self, "discont");
  const GstClockTime pts = GST_BUFFER_PTS(buf);
  GstClockTime duration = GST_BUFFER_DURATION(buf);
  if (!GST_CLOCK_TIME_IS_VALID(duration) && st.in_fps_n > 0)
    duration = gst_util_uint64_scale_int(GST_SECOND, st.in_fps_d, st.in_fps_n);
  gst_buffer_unref(buf);
  st.frames_in++;
  if (!ensure_renderer(self, f.shape)) return GST_FLOW_ERROR;
  try {
    if (!st.camera) choose_camera(self, f);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }

  if (st.follower) {
    const bool timed = GST_CLOCK_TIME_IS_VALID(pts) && GST_CLOCK_TIME_IS_VALID(st.last_pts) && pts > st.last_pts;
    st.view = st.follower->follow(f.joints[0], timed ? static_cast<double>(pts - st.last_pts) / GST_SECOND : 0.0);
  }
  st.last_pts = pts;

  /* Output frame k is at k / rate: each pose covers the frames that start within its span. Frames
   * that start before this pose belong to poses that never came (dropped upstream, as a live
   * pipeline's leaky queue does): they are skipped, not drawn late with this pose. */
  const gint fps_n = st.video.fps_n, fps_d = st.video.fps_d;
  if (fps_n <= 0 || !GST_CLOCK_TIME_IS_VALID(pts)) {
    const GstClockTime d = fps_n > 0 ? gst_util_uint64_scale_int(GST_SECOND, fps_d, fps_n) : duration;
    return render_and_push(self, f, pts, d);
  }
  auto frame_time = [&](gint64 k) { return gst_util_uint64_scale(static_cast<guint64>(k), fps_d * GST_SECOND, fps_n); };
  if (st.next_frame < 0)
    st.next_frame = static_cast<gint64>(gst_util_uint64_scale_ceil(pts, fps_n, fps_d * GST_SECOND));
  // Each pose takes the frames that start in [pts, pts + duration), both ends 1 ms early: beyond
  // rounding, under a frame, so that a pose one frame long takes one frame however its time falls.
  // A pose without a duration takes the frames up to its time.
  const bool spanned = GST_CLOCK_TIME_IS_VALID(duration) && duration > 0;
  const GstClockTime early = spanned ? GST_MSECOND : 0, end = spanned ? pts + duration : pts + 1;
  while (spanned && frame_time(st.next_frame) + early <= pts) st.next_frame++;
  GstFlowReturn ret = GST_FLOW_OK;
  while (ret == GST_FLOW_OK && frame_time(st.next_frame) + early < end) {
    const GstClockTime t = frame_time(st.next_frame);
    ret = render_and_push(self, f, t, frame_time(st.next_frame + 1) - t);
    st.next_frame++;
  }
  return ret;
}

static gboolean at_smpl_render_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = AT_SMPL_RENDER(parent);
  AtSmplRenderState& st = *self->state;
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps;
      gst_event_parse_caps(event, &caps);
      std::string model;
      int shapes = 0;
      gint n = 0, d = 1;
      const bool ok = at_body_pose_format_from_caps(caps, model, shapes, n, d);
      gst_event_unref(event);
      if (!ok || !st.model) return FALSE;
      if (model != st.model->name)
        GST_WARNING_OBJECT(self, "poses are for body model '%s', rendering with '%s'", model.c_str(), st.model->name.c_str());
      st.shapes = shapes;
      st.have_pose_caps = true;
      st.in_fps_n = n;
      st.in_fps_d = d;
      return negotiate(self);
    }
    case GST_EVENT_FLUSH_STOP:
      reset_timeline(self, "flush-stop");
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_SEGMENT:
      reset_timeline(self, "segment");
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS:
      GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " poses in, %" G_GUINT64_FORMAT " frames out, %.2f ms per frame",
                      st.frames_in, st.frames_out, st.frames_out ? 1000.0 * st.render_seconds / st.frames_out : 0.0);
      release_gl(self, "eos");  // on the streaming thread, where it was made
      return gst_pad_event_default(pad, parent, event);
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

static GstStateChangeReturn at_smpl_render_change_state(GstElement* element, GstStateChange transition) {
  auto* self = AT_SMPL_RENDER(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED && !start(self)) return GST_STATE_CHANGE_FAILURE;
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(at_smpl_render_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) {
    reset_timeline(self, "ready");
    self->latency->reset();
    stop(self);
  }
  return ret;
}

/* Text properties are checked when set; a bad value is refused with a warning, the old one stays. */
static bool validate(GstSmplRender* self, guint id, const std::string& v) {
  try {
    if (id == PROP_INTRINSICS && !v.empty()) at::parseIntrinsics(v);
    if (id == PROP_EXTRINSICS && !v.empty()) {
      Eigen::Matrix3d R;
      Eigen::Vector3d t;
      at::parseExtrinsics(v, R, t);
    }
    if (id == PROP_BACKGROUND && !v.empty() && v != "transparent") {
      if (v[0] == '#') at::parseBackground(v);
      else if (!g_file_test(v.c_str(), G_FILE_TEST_IS_REGULAR)) throw std::invalid_argument("background image " + v + " does not exist");
    }
    if (id == PROP_TEXTURE && !v.empty() && !g_file_test(v.c_str(), G_FILE_TEST_IS_REGULAR))
      throw std::invalid_argument("texture " + v + " does not exist");
  } catch (const std::exception& e) {
    GST_WARNING_OBJECT(self, "%s: ignored", e.what());
    g_warning("smplrender: %s", e.what());
    return false;
  }
  return true;
}

static void at_smpl_render_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_SMPL_RENDER(object);
  AtSmplRenderSettings& s = *self->settings;
  auto text = [&] { return std::string(g_value_get_string(value) ? g_value_get_string(value) : ""); };
  switch (id) {
    case PROP_BACKEND: s.backend = static_cast<at::GlBackend>(g_value_get_enum(value)); break;
    case PROP_MODE:
      s.mode = static_cast<at::RenderMode>(g_value_get_enum(value));
      self->state->render.mode = s.mode;
      break;
    case PROP_MODEL: s.model = text(); break;
    case PROP_TEXTURE: if (validate(self, id, text())) s.texture = text(); break;
    case PROP_BACKGROUND:
      if (validate(self, id, text())) {
        s.background = text().empty() ? "transparent" : text();
        s.background_set = true;
      }
      break;
    case PROP_INTRINSICS: if (validate(self, id, text())) s.intrinsics = text(); break;
    case PROP_EXTRINSICS: if (validate(self, id, text())) s.extrinsics = text(); break;
    case PROP_CAMERA_FOV: s.fov = g_value_get_double(value); break;
    case PROP_FOLLOW: s.follow = g_value_get_boolean(value); break;
    case PROP_ANTIALIAS:
      s.antialias = static_cast<at::Antialias>(g_value_get_enum(value));
      self->state->render.antialias = s.antialias;
      break;
    case PROP_SAMPLES:
      s.samples = g_value_get_int(value);
      self->state->render.samples = s.samples;
      break;
    case PROP_DEPTH_NEAR: s.depth_near = g_value_get_double(value); break;
    case PROP_DEPTH_FAR: s.depth_far = g_value_get_double(value); break;
    case PROP_TARGET: {
      const std::string dir = text();
      try {
        if (!dir.empty()) at::loadTargetProfile(dir);  // checked now, loaded at start
        s.target = dir;
      } catch (const std::exception& e) {
        GST_WARNING_OBJECT(self, "%s: ignored", e.what());
        g_warning("smplrender: %s", e.what());
      }
      break;
    }
    case PROP_APPEARANCE: s.view_dependent = g_value_get_enum(value) == APPEARANCE_VIEWS; break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_smpl_render_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_SMPL_RENDER(object);
  const AtSmplRenderSettings& s = *self->settings;
  switch (id) {
    case PROP_BACKEND: g_value_set_enum(value, static_cast<gint>(s.backend)); break;
    case PROP_MODE: g_value_set_enum(value, static_cast<gint>(s.mode)); break;
    case PROP_MODEL: g_value_set_string(value, s.model.c_str()); break;
    case PROP_TEXTURE: g_value_set_string(value, s.texture.c_str()); break;
    case PROP_BACKGROUND: g_value_set_string(value, s.background.c_str()); break;
    case PROP_INTRINSICS: g_value_set_string(value, s.intrinsics.c_str()); break;
    case PROP_EXTRINSICS: g_value_set_string(value, s.extrinsics.c_str()); break;
    case PROP_CAMERA_FOV: g_value_set_double(value, s.fov); break;
    case PROP_FOLLOW: g_value_set_boolean(value, s.follow); break;
    case PROP_ANTIALIAS: g_value_set_enum(value, static_cast<gint>(s.antialias)); break;
    case PROP_SAMPLES: g_value_set_int(value, s.samples); break;
    case PROP_DEPTH_NEAR: g_value_set_double(value, s.depth_near); break;
    case PROP_DEPTH_FAR: g_value_set_double(value, s.depth_far); break;
    case PROP_TARGET: g_value_set_string(value, s.target.c_str()); break;
    case PROP_APPEARANCE: g_value_set_enum(value, s.view_dependent ? APPEARANCE_VIEWS : APPEARANCE_FUSED); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_smpl_render_finalize(GObject* object) {
  auto* self = AT_SMPL_RENDER(object);
  stop(self);
  delete self->state;
  delete self->latency;
  delete self->settings;
  G_OBJECT_CLASS(at_smpl_render_parent_class)->finalize(object);
}

static void at_smpl_render_class_init(GstSmplRenderClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_smpl_render_set_property;
  gobject_class->get_property = at_smpl_render_get_property;
  gobject_class->finalize = at_smpl_render_finalize;
  element_class->change_state = at_smpl_render_change_state;
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  const auto live = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(gobject_class, PROP_BACKEND,
      g_param_spec_enum("backend", "GL backend", "Where the OpenGL context comes from", at_gl_backend_get_type(),
                        static_cast<gint>(at::GlBackend::Auto), flags));
  g_object_class_install_property(gobject_class, PROP_MODE,
      g_param_spec_enum("mode", "Mode", "What to draw", at_render_mode_get_type(), static_cast<gint>(at::RenderMode::Texture),
                        live));
  g_object_class_install_property(gobject_class, PROP_MODEL,
      g_param_spec_string("model", "Body model",
                          "Body model file (.atbm, or an SMPL .npz); empty: ACTIONTRANSFER_MODEL or the built MakeHuman model",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_TEXTURE,
      g_param_spec_string("texture", "Texture", "UV atlas image (row 0 at v = 1); empty: part colours with a checker",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_BACKGROUND,
      g_param_spec_string("background", "Background",
                          "transparent, #RRGGBB, #RRGGBBAA, or an image file scaled to the frame (with target and not set: the "
                          "target's plate)", "transparent", flags));
  g_object_class_install_property(gobject_class, PROP_INTRINSICS,
      g_param_spec_string("intrinsics", "Intrinsics", "Camera fx,fy,cx,cy in output pixels; empty: from camera-fov", "",
                          flags));
  g_object_class_install_property(gobject_class, PROP_EXTRINSICS,
      g_param_spec_string("extrinsics", "Extrinsics",
                          "World-to-camera rx,ry,rz (Rodrigues),tx,ty,tz (metres), OpenCV axes; empty: in front of the "
                          "first frame's body, showing all of it",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_CAMERA_FOV,
      g_param_spec_double("camera-fov", "Camera field of view", "Vertical field of view of the default camera, degrees",
                          5.0, 150.0, DEFAULT_CAMERA_FOV, flags));
  g_object_class_install_property(gobject_class, PROP_FOLLOW,
      g_param_spec_boolean("follow", "Follow", "The default camera slides over the floor with the body, keeping it in view "
                           "(not with extrinsics)", TRUE, flags));
  g_object_class_install_property(gobject_class, PROP_ANTIALIAS,
      g_param_spec_enum("antialias", "Anti-aliasing", "How the body's edge blends into what is behind it",
                        at_antialias_get_type(), static_cast<gint>(at::Antialias::Edge), flags));
  g_object_class_install_property(gobject_class, PROP_SAMPLES,
      g_param_spec_int("samples", "MSAA samples", "Samples a pixel with antialias=multisample (0: none)", 0, 16,
                       DEFAULT_SAMPLES, flags));
  g_object_class_install_property(gobject_class, PROP_DEPTH_NEAR,
      g_param_spec_double("depth-near", "Depth near", "Depth mode: distance drawn white, metres (0: 1 m before the body)",
                          0.0, 1000.0, 0.0, flags));
  g_object_class_install_property(gobject_class, PROP_DEPTH_FAR,
      g_param_spec_double("depth-far", "Depth far", "Depth mode: distance drawn darkest, metres (0: 1 m behind the body)",
                          0.0, 1000.0, 0.0, flags));
  g_object_class_install_property(gobject_class, PROP_TARGET,
      g_param_spec_string("target", "Target profile",
                          "Target profile folder (actiontransfer target): its texture, its photo's camera and frame size, "
                          "and the photo without the person as background (unless texture, intrinsics, extrinsics or "
                          "background say otherwise)", "", flags));
  g_object_class_install_property(gobject_class, PROP_APPEARANCE,
      g_param_spec_enum("appearance", "Appearance", "How a target's texture is drawn (texture mode)", at_appearance_get_type(),
                        APPEARANCE_VIEWS, flags));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Body pose renderer", "Filter/Converter/Video",
                                        "Renders the posed, textured body model offscreen (EGL or OSMesa)",
                                        "actiontransfer developers");
  GST_DEBUG_CATEGORY_INIT(smplrender_debug, "smplrender", 0, "body pose renderer");
  gst_type_mark_as_plugin_api(at_gl_backend_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(at_render_mode_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(at_appearance_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(at_antialias_get_type(), static_cast<GstPluginAPIFlags>(0));
}

static void at_smpl_render_init(GstSmplRender* self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, at_smpl_render_chain);
  gst_pad_set_event_function(self->sinkpad, at_smpl_render_sink_event);
  gst_pad_set_query_function(self->sinkpad, at_smpl_render_sink_query);
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_set_query_function(self->srcpad, at_smpl_render_src_query);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
  self->latency = new ProcessingLatency();
  self->settings = new AtSmplRenderSettings();
  self->state = new AtSmplRenderState();
  self->state->render.samples = DEFAULT_SAMPLES;
  gst_video_info_init(&self->state->video);
}
