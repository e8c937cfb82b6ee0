/**
 * SECTION:element-motionenc
 *
 * Writes a skeleton stream as a motion file: our JSON skeleton-sequence format (streamed frame by
 * frame; a body-pose stream becomes the body-pose JSON: shape, rotations, translation and joints per
 * frame) or BVH (the layout's tree with its joint names, bone lengths of the first frame,
 * ZYX Euler rotations). BVH also streams when downstream can seek (filesink): the frame count in
 * the header is rewritten at EOS; otherwise the whole file goes out at EOS.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=131_01.bvh ! motionparse ! skelretarget ! motionenc format=bvh ! filesink location=out.bvh
 * ]|
 */
#include "gstmotionenc.h"

#include <cstring>

#include "body/obj_export.h"
#include "bodyposestream.h"
#include "motion/json_skeleton.h"

GST_DEBUG_CATEGORY_STATIC(motionenc_debug);
#define GST_CAT_DEFAULT motionenc_debug

enum { FORMAT_JSON = 0, FORMAT_BVH = 1 };
enum { PROP_0, PROP_FORMAT };
#define DEFAULT_FORMAT FORMAT_JSON

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(AT_SKELETON_CAPS "; " AT_BODY_POSE_CAPS));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-skeleton-json; application/x-bvh"));

GType at_motion_file_format_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {{FORMAT_JSON, "actiontransfer JSON skeleton sequence", "json"},
                                      {FORMAT_BVH, "BVH motion capture", "bvh"},
                                      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtMotionFileFormat", values));
  return type;
}

G_DEFINE_TYPE(GstMotionEnc, at_motion_enc, GST_TYPE_ELEMENT);

static void reset(GstMotionEnc* self) {
  self->started = FALSE;
  self->frames = 0;
  self->bytes_out = 0;
  self->bvh->reset();
  self->bvh_motion->clear();
  self->bvh_seekable = FALSE;
  self->bvh_count_offset = 0;
}

static GstFlowReturn push_text(GstMotionEnc* self, const std::string& text) {
  if (!self->started) {
    GstCaps* caps = gst_caps_new_empty_simple(self->format == FORMAT_BVH ? "application/x-bvh" : "application/x-skeleton-json");
    gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
    gst_caps_unref(caps);
    GstSegment segment;
    gst_segment_init(&segment, GST_FORMAT_BYTES);
    gst_pad_push_event(self->srcpad, gst_event_new_segment(&segment));
    self->started = TRUE;
  }
  if (text.empty()) return GST_FLOW_OK;
  GstBuffer* buf = gst_buffer_new_memdup(text.data(), text.size());
  GST_BUFFER_OFFSET(buf) = self->bytes_out;
  self->bytes_out += text.size();
  GST_BUFFER_OFFSET_END(buf) = self->bytes_out;
  return gst_pad_push(self->srcpad, buf);
}

static double frame_time(const AtSkeletonFormat& f) {
  return f.fps_n > 0 ? static_cast<double>(f.fps_d) / f.fps_n : 1.0 / 30.0;
}

#define BVH_FRAMES_KEY "Frames: "
#define BVH_COUNT_WIDTH 12

/* The header with the frame count padded to a fixed width, so it can be rewritten in place. */
static std::string bvh_header(GstMotionEnc* self, guint64 frames) {
  std::string h = (*self->bvh)->header(frame_time(*self->in), static_cast<long>(frames));
  const auto at = h.find(BVH_FRAMES_KEY);
  const auto end = h.find('\n', at);
  std::string count = std::to_string(frames);
  count.resize(BVH_COUNT_WIDTH, ' ');
  return h.substr(0, at + strlen(BVH_FRAMES_KEY)) + count + h.substr(end);
}

/* Seeks downstream back to the frame count and writes the real one. */
static GstFlowReturn rewrite_bvh_count(GstMotionEnc* self) {
  GstSegment segment;
  gst_segment_init(&segment, GST_FORMAT_BYTES);
  segment.start = self->bvh_count_offset;
  segment.position = self->bvh_count_offset;
  if (!gst_pad_push_event(self->srcpad, gst_event_new_segment(&segment))) {
    GST_ELEMENT_WARNING(self, STREAM, MUX, ("could not seek back to write the BVH frame count"), (nullptr));
    return GST_FLOW_OK;
  }
  std::string count = std::to_string(self->frames);
  count.resize(BVH_COUNT_WIDTH, ' ');
  GstBuffer* buf = gst_buffer_new_memdup(count.data(), count.size());
  GST_BUFFER_OFFSET(buf) = self->bvh_count_offset;
  return gst_pad_push(self->srcpad, buf);
}

/* Body poses: the JSON export with shape, rotations, translation and the model's joints. */
static GstFlowReturn chain_body_pose(GstMotionEnc* self, GstBuffer* buf) {
  AtBodyPoseFrame f;
  const bool ok = at_body_pose_from_buffer(buf, self->pose_shapes, f);
  gst_buffer_unref(buf);
  if (!ok) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("body pose %" G_GUINT64_FORMAT ": wrong size or non-finite values", self->frames), (nullptr));
    return GST_FLOW_ERROR;
  }
  std::string text;
  if (self->frames == 0) text = at::poseJsonHeader(*self->pose_model, 1.0 / frame_time(*self->in));
  text += at::poseJsonFrame(f.shape, f.rotations, f.translation, f.joints, self->frames == 0);
  self->frames++;
  return push_text(self, text);
}

static GstFlowReturn at_motion_enc_chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  auto* self = AT_MOTION_ENC(parent);
  if (!self->have_format) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("no skeleton caps before the first buffer"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  if (self->body_pose) return chain_body_pose(self, buf);
  at::Skeleton s;
  std::string why;
  const bool ok = at_skeleton_from_buffer(buf, *self->in->layout, s, why);
  gst_buffer_unref(buf);
  if (!ok) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("frame %" G_GUINT64_FORMAT ": %s", self->frames, why.c_str()), (nullptr));
    return GST_FLOW_ERROR;
  }
  if (!why.empty()) GST_ELEMENT_WARNING(self, STREAM, FORMAT, ("frame %" G_GUINT64_FORMAT ": %s", self->frames, why.c_str()), (nullptr));
  GstFlowReturn ret = GST_FLOW_OK;
  if (self->format == FORMAT_JSON) {
    std::string text;
    if (self->frames == 0) text = at::jsonSequenceHeader(*self->in->layout, self->in->space, 1.0 / frame_time(*self->in));
    text += at::jsonSequenceFrame(s, self->frames == 0);
    ret = push_text(self, text);
  } else {
    if (!*self->bvh) {
      self->bvh->reset(new at::BvhWriter(s));
      GstQuery* q = gst_query_new_seeking(GST_FORMAT_BYTES);
      gboolean seekable = FALSE;
      if (gst_pad_peer_query(self->srcpad, q)) gst_query_parse_seeking(q, nullptr, &seekable, nullptr, nullptr);
      gst_query_unref(q);
      self->bvh_seekable = seekable;
      GST_DEBUG_OBJECT(self, "downstream %s seekable", seekable ? "is" : "is not");
      if (seekable) {
        const std::string header = bvh_header(self, 0);
        self->bvh_count_offset = header.find(BVH_FRAMES_KEY) + strlen(BVH_FRAMES_KEY);
        ret = push_text(self, header);
      }
    }
    std::string line = (*self->bvh)->motionLine(s) + "\n";
    if (self->bvh_seekable) ret = ret == GST_FLOW_OK ? push_text(self, line) : ret;
    else *self->bvh_motion += line;
  }
  self->frames++;
  return ret;
}

static gboolean at_motion_enc_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = AT_MOTION_ENC(parent);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps;
      gst_event_parse_caps(event, &caps);
      std::string model;
      gint shapes = 0, fps_n = 0, fps_d = 1;
      if (at_body_pose_format_from_caps(caps, model, shapes, fps_n, fps_d)) {
        gst_event_unref(event);
        if (self->format != FORMAT_JSON) {
          GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("body poses are written as JSON only (format=json)"), (nullptr));
          return FALSE;
        }
        self->body_pose = TRUE;
        self->pose_shapes = shapes;
        *self->pose_model = model;
        self->in->fps_n = fps_n;
        self->in->fps_d = fps_d;
        self->have_format = TRUE;
        return TRUE;
      }
      AtSkeletonFormat f;
      const gboolean ok = at_skeleton_format_from_caps(caps, f);
      if (ok) {
        if (self->have_format && self->frames > 0 && f.layout != self->in->layout) {
          GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("the skeleton layout changed mid-stream"), (nullptr));
          gst_event_unref(event);
          return FALSE;
        }
        *self->in = f;
        self->have_format = TRUE;
      }
      gst_event_unref(event);
      return ok;
    }
    case GST_EVENT_SEGMENT:
      gst_event_unref(event); /* a BYTES segment goes out with the first bytes */
      return TRUE;
    case GST_EVENT_FLUSH_STOP:
      reset(self);
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS: {
      GstFlowReturn ret = GST_FLOW_OK;
      if (self->frames == 0) {
        GST_ELEMENT_WARNING(self, STREAM, FORMAT, ("no frames to write"), ("the skeleton stream was empty"));
        if (self->format == FORMAT_JSON && self->have_format)
          ret = push_text(self, at::jsonSequenceHeader(*self->in->layout, self->in->space, 1.0 / frame_time(*self->in)) +
                                    at::jsonSequenceFooter());
      } else if (self->body_pose) {
        ret = push_text(self, at::poseJsonFooter());
      } else if (self->format == FORMAT_JSON) {
        ret = push_text(self, at::jsonSequenceFooter());
      } else if (self->bvh_seekable) {
        ret = rewrite_bvh_count(self);
      } else {
        ret = push_text(self, bvh_header(self, self->frames) + *self->bvh_motion);
        self->bvh_motion->clear();
      }
      GST_INFO_OBJECT(self, "wrote %" G_GUINT64_FORMAT " frames, %" G_GUINT64_FORMAT " bytes (%s)", self->frames,
                      self->bytes_out, gst_flow_get_name(ret));
      return gst_pad_push_event(self->srcpad, event);
    }
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

static GstStateChangeReturn at_motion_enc_change_state(GstElement* element, GstStateChange transition) {
  auto* self = AT_MOTION_ENC(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
    reset(self);
    self->have_format = FALSE;
    self->body_pose = FALSE;
  }
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(at_motion_enc_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) reset(self);
  return ret;
}

static void at_motion_enc_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_MOTION_ENC(object);
  switch (id) {
    case PROP_FORMAT: self->format = g_value_get_enum(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_motion_enc_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_MOTION_ENC(object);
  switch (id) {
    case PROP_FORMAT: g_value_set_enum(value, self->format); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_motion_enc_finalize(GObject* object) {
  auto* self = AT_MOTION_ENC(object);
  delete self->in;
  delete self->pose_model;
  delete self->bvh;
  delete self->bvh_motion;
  G_OBJECT_CLASS(at_motion_enc_parent_class)->finalize(object);
}

static void at_motion_enc_class_init(GstMotionEncClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_motion_enc_set_property;
  gobject_class->get_property = at_motion_enc_get_property;
  gobject_class->finalize = at_motion_enc_finalize;
  element_class->change_state = at_motion_enc_change_state;
  g_object_class_install_property(gobject_class, PROP_FORMAT,
      g_param_spec_enum("format", "Format", "File format to write", AT_TYPE_MOTION_FILE_FORMAT, DEFAULT_FORMAT,
                        static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY)));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Motion file encoder", "Codec/Encoder/Skeleton",
                                        "Writes skeleton streams as JSON or BVH motion files", "actiontransfer developers");
  GST_DEBUG_CATEGORY_INIT(motionenc_debug, "motionenc", 0, "motion file encoder");
  gst_type_mark_as_plugin_api(AT_TYPE_MOTION_FILE_FORMAT, static_cast<GstPluginAPIFlags>(0));
}

static void at_motion_enc_init(GstMotionEnc* self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, at_motion_enc_chain);
  gst_pad_set_event_function(self->sinkpad, at_motion_enc_sink_event);
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
  self->format = DEFAULT_FORMAT;
  self->in = new AtSkeletonFormat();
  self->body_pose = FALSE;
  self->pose_shapes = 0;
  self->pose_model = new std::string();
  self->have_format = FALSE;
  self->bvh = new std::unique_ptr<at::BvhWriter>();
  self->bvh_motion = new std::string();
  reset(self);
}
