/**
 * SECTION:element-motionparse
 *
 * Parses a motion file (BVH, TRC, or actiontransfer JSON; recognised by content) into a
 * skeleton stream of a chosen joint layout, one buffer per frame with timestamps from the file's
 * frame rate. BVH units are scaled to metres by the skeleton's measured height; a rest pose at
 * the start (the CMU T-pose) is dropped. A layout or frame rate fixed by downstream caps wins
 * over the properties.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=131_01.bvh ! motionparse ! application/x-skeleton,layout=h36m-17,framerate=30/1 ! motionenc format=json ! filesink location=walk.json
 * ]|
 */
#include "gstmotionparse.h"

#include <cmath>

#include "common/error.h"
#include "skeletonstream.h"

GST_DEBUG_CATEGORY_STATIC(motionparse_debug);
#define GST_CAT_DEFAULT motionparse_debug

enum { PROP_0, PROP_LAYOUT, PROP_UNITS, PROP_HEIGHT, PROP_REST_FRAME, PROP_UP_AXIS, PROP_FRAMERATE };

#define DEFAULT_LAYOUT 0 /* smpl-24 */
#define DEFAULT_UNITS "auto"
#define DEFAULT_HEIGHT 0.0
#define DEFAULT_REST_FRAME 0 /* auto */
#define DEFAULT_UP_AXIS 0    /* auto */
#define MIN_DETECT_BYTES 64

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("application/x-bvh; application/x-trc; application/x-skeleton-json; text/plain"));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(AT_SKELETON_CAPS));

GType at_rest_frame_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::RestFrame::Auto), "Drop frame 0 when it is a rest pose (a jump far larger than the motion)", "auto"},
      {static_cast<gint>(at::RestFrame::Keep), "Keep frame 0", "keep"},
      {static_cast<gint>(at::RestFrame::Drop), "Always drop frame 0", "drop"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtRestFrame", values));
  return type;
}

GType at_up_axis_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {{static_cast<gint>(at::UpAxis::Auto), "From the data (TRC)", "auto"},
                                      {static_cast<gint>(at::UpAxis::Y), "Y up", "y"},
                                      {static_cast<gint>(at::UpAxis::Z), "Z up", "z"},
                                      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtUpAxis", values));
  return type;
}

G_DEFINE_TYPE(GstMotionParse, at_motion_parse, GST_TYPE_ELEMENT);

static void reset_stream(GstMotionParse* self) {
  self->head->clear();
  self->stream->reset();
  self->started = FALSE;
  self->frames_in = 0;
  self->frames_out = 0;
  self->window->clear();
  self->window_first = 0;
  self->stopped = FALSE;
}

/* What downstream asks for: a layout or frame rate fixed in the peer's caps
 * (`motionparse ! application/x-skeleton,layout=h36m-17,framerate=30/1`) wins over the properties. */
static void downstream_preferences(GstMotionParse* self, const at::JointLayout** layout, gint* fps_n, gint* fps_d) {
  GstCaps* templ = gst_pad_get_pad_template_caps(self->srcpad);
  GstCaps* peer = gst_pad_peer_query_caps(self->srcpad, templ);
  gst_caps_unref(templ);
  if (peer && !gst_caps_is_empty(peer) && !gst_caps_is_any(peer)) {
    const GstStructure* st = gst_caps_get_structure(peer, 0);
    const GValue* l = gst_structure_get_value(st, "layout");
    if (layout && l && G_VALUE_HOLDS_STRING(l)) {
      if (const at::JointLayout* found = at::findJointLayout(g_value_get_string(l))) *layout = found;
    }
    const GValue* r = gst_structure_get_value(st, "framerate");
    if (fps_n && r && GST_VALUE_HOLDS_FRACTION(r) && gst_value_get_fraction_numerator(r) > 0) {
      *fps_n = gst_value_get_fraction_numerator(r);
      *fps_d = gst_value_get_fraction_denominator(r);
    }
  }
  if (peer) gst_caps_unref(peer);
}

static at::MotionReadOptions read_options(GstMotionParse* self) {
  at::MotionReadOptions o;
  o.layout = &at_joint_layout_from_enum(self->layout);
  downstream_preferences(self, &o.layout, nullptr, nullptr);
  *self->out_layout = o.layout;
  o.metresPerUnit = self->units_value;
  o.stature = self->height;
  o.restFrame = static_cast<at::RestFrame>(self->rest_frame);
  o.up = static_cast<at::UpAxis>(self->up_axis);
  return o;
}

static gboolean send_start(GstMotionParse* self) {
  const double fps = (*self->stream)->fps();
  self->in_fps = fps;
  self->resample_n = self->out_fps_n;
  self->resample_d = self->out_fps_d;
  downstream_preferences(self, nullptr, &self->resample_n, &self->resample_d);
  if (self->resample_n > 0) {
    self->fps_n = self->resample_n;
    self->fps_d = self->resample_d;
  } else {
    gst_util_double_to_fraction(fps, &self->fps_n, &self->fps_d);
  }
  AtSkeletonFormat f{*self->out_layout, (*self->stream)->space(), self->fps_n, self->fps_d};
  GstCaps* caps = at_skeleton_caps_new(f);
  GST_INFO_OBJECT(self, "%s -> %" GST_PTR_FORMAT, (*self->stream)->describe().c_str(), caps);
  gboolean ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
  gst_caps_unref(caps);
  GstSegment segment;
  gst_segment_init(&segment, GST_FORMAT_TIME);
  ok = gst_pad_push_event(self->srcpad, gst_event_new_segment(&segment)) && ok;
  self->started = TRUE;
  return ok;
}

static GstFlowReturn push_frame(GstMotionParse* self, const at::Skeleton& s) {
  GstBuffer* buf = at_skeleton_buffer_new(s);
  GST_BUFFER_PTS(buf) = gst_util_uint64_scale(self->frames_out, GST_SECOND * self->fps_d, self->fps_n);
  GST_BUFFER_DURATION(buf) =
      gst_util_uint64_scale(self->frames_out + 1, GST_SECOND * self->fps_d, self->fps_n) - GST_BUFFER_PTS(buf);
  GST_BUFFER_OFFSET(buf) = self->frames_out;
  if (self->frames_out == 0) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
  self->frames_out++;
  return gst_pad_push(self->srcpad, buf);
}

/* Output frame k is at time k / out_fps: linear interpolation between the two source frames
 * around it (the same frame when the rates are equal). */
static GstFlowReturn push_resampled(GstMotionParse* self, gboolean at_eos) {
  if (self->resample_n <= 0) {
    GstFlowReturn ret = GST_FLOW_OK;
    while (!self->window->empty() && ret == GST_FLOW_OK) {
      ret = push_frame(self, self->window->front());
      self->window->pop_front();
      self->window_first++;
    }
    return ret;
  }
  while (true) {
    const double t = static_cast<double>(self->frames_out) * self->resample_d / self->resample_n;
    const double src = t * self->in_fps;
    const guint64 i0 = static_cast<guint64>(std::floor(src + 1e-9));
    const double w = std::max(0.0, src - static_cast<double>(i0));
    while (self->window_first < i0 && self->window->size() > 1) {
      self->window->pop_front();
      self->window_first++;
    }
    if (self->window->empty() || self->window_first > i0) return GST_FLOW_OK;
    at::Skeleton s;
    if (self->window->size() >= 2 && self->window_first == i0) {
      const at::Skeleton &a = (*self->window)[0], &b = (*self->window)[1];
      s = a;
      for (int j = 0; j < s.size(); ++j) {
        s.position[j] = (1 - w) * a.position[j] + w * b.position[j];
        s.confidence[j] = std::min(a.confidence[j], b.confidence[j]);
      }
    } else if (at_eos && self->window_first == i0 && w < 1e-9) {
      s = self->window->front();
    } else {
      return GST_FLOW_OK;  // need the next source frame
    }
    GstFlowReturn ret = push_frame(self, s);
    if (ret != GST_FLOW_OK) return ret;
  }
}

static GstFlowReturn drain(GstMotionParse* self, gboolean at_eos) {
  auto& stream = *self->stream;
  if (!stream || !stream->headerReady()) return GST_FLOW_OK;
  if (!self->started && !send_start(self)) GST_DEBUG_OBJECT(self, "downstream refused caps or segment");
  at::Skeleton s;
  while (stream->next(s)) {
    self->window->push_back(std::move(s));
    self->frames_in++;
    GstFlowReturn ret = push_resampled(self, FALSE);
    if (ret != GST_FLOW_OK) return ret;
  }
  return at_eos ? push_resampled(self, TRUE) : GST_FLOW_OK;
}

static GstFlowReturn post_input_error(GstMotionParse* self, const std::exception& e) {
  GST_ELEMENT_ERROR(self, STREAM, DECODE, ("%s", e.what()), ("motion file parse error"));
  return GST_FLOW_ERROR;
}

/* Creates the motion stream once enough bytes are in to recognise the format (or at EOS, with
 * whatever there is). Throws InputError for content that is no motion file. */
static bool ensure_stream(GstMotionParse* self, gboolean at_eos) {
  if (*self->stream) return true;
  const auto nonblank = self->head->find_first_not_of(" \t\r\n");
  if (nonblank == std::string::npos) {
    if (at_eos) throw at::InputError(*self->source_name, 0, "empty file: no motion data");
    return false;
  }
  if (!at_eos && self->head->size() - nonblank < MIN_DETECT_BYTES) return false;
  const at::MotionFormat format = at::detectMotionFormat(*self->head);
  if (format == at::MotionFormat::Unknown)
    throw at::InputError(*self->source_name, 1, "not a BVH, TRC or actiontransfer JSON motion file");
  GST_DEBUG_OBJECT(self, "format %s", std::string(at::motionFormatName(format)).c_str());
  *self->stream = at::makeMotionStream(format, read_options(self), *self->source_name);
  (*self->stream)->feed(*self->head);
  self->head->clear();
  return true;
}

static GstFlowReturn feed(GstMotionParse* self, const char* data, gsize size) {
  try {
    if (*self->stream) {
      (*self->stream)->feed(std::string_view(data, size));
    } else {
      self->head->append(data, size);
      if (!ensure_stream(self, FALSE)) return GST_FLOW_OK;
    }
    return drain(self, FALSE);
  } catch (const std::exception& e) {
    return post_input_error(self, e);
  }
}

static GstFlowReturn at_motion_parse_chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  auto* self = AT_MOTION_PARSE(parent);
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) {
    gst_buffer_unref(buf);
    return GST_FLOW_ERROR;
  }
  GstFlowReturn ret = feed(self, reinterpret_cast<const char*>(map.data), map.size);
  gst_buffer_unmap(buf, &map);
  gst_buffer_unref(buf);
  if (ret != GST_FLOW_OK) self->stopped = TRUE;
  return ret;
}

/* The file name, for error messages: asked of upstream (filesrc answers the URI query). */
static void learn_source_name(GstMotionParse* self) {
  GstQuery* q = gst_query_new_uri();
  if (gst_pad_peer_query(self->sinkpad, q)) {
    gchar* uri = nullptr;
    gst_query_parse_uri(q, &uri);
    if (uri) {
      gchar* path = g_filename_from_uri(uri, nullptr, nullptr);
      *self->source_name = path ? path : uri;
      g_free(path);
      g_free(uri);
    }
  }
  gst_query_unref(q);
}

static gboolean at_motion_parse_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = AT_MOTION_PARSE(parent);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_STREAM_START:
      learn_source_name(self);
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_CAPS:
    case GST_EVENT_SEGMENT:
      /* bytes in, timed frames out: our own caps and TIME segment go out with the first frame */
      gst_event_unref(event);
      return TRUE;
    case GST_EVENT_FLUSH_STOP:
      reset_stream(self);
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS: {
      GstFlowReturn ret = GST_FLOW_OK;
      /* After a flow error upstream stops mid-file: the cut is not the file's fault. */
      if (self->stopped) return gst_pad_push_event(self->srcpad, event);
      try {
        ensure_stream(self, TRUE);
        (*self->stream)->finish();
        ret = drain(self, TRUE);
      } catch (const std::exception& e) {
        ret = post_input_error(self, e);
      }
      if (ret == GST_FLOW_ERROR) {
        gst_event_unref(event);
        return FALSE;
      }
      GST_INFO_OBJECT(self, "EOS after %" G_GUINT64_FORMAT " file frames, %" G_GUINT64_FORMAT " buffers", self->frames_in,
                      self->frames_out);
      return gst_pad_push_event(self->srcpad, event);
    }
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

/* DURATION from the file's header once it is in; the stream is not seekable (push mode). */
static gboolean at_motion_parse_src_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  auto* self = AT_MOTION_PARSE(parent);
  switch (GST_QUERY_TYPE(query)) {
    case GST_QUERY_DURATION: {
      GstFormat format;
      gst_query_parse_duration(query, &format, nullptr);
      const auto& stream = *self->stream;
      if (format != GST_FORMAT_TIME || !stream || !stream->headerReady() || stream->expectedFrames() <= 0) return FALSE;
      gst_query_set_duration(query, GST_FORMAT_TIME,
                             static_cast<gint64>(GST_SECOND * (stream->expectedFrames() / stream->fps())));
      return TRUE;
    }
    case GST_QUERY_SEEKING: {
      GstFormat format;
      gst_query_parse_seeking(query, &format, nullptr, nullptr, nullptr);
      gst_query_set_seeking(query, format, FALSE, 0, -1);
      return TRUE;
    }
    default:
      return gst_pad_query_default(pad, parent, query);
  }
}

static GstStateChangeReturn at_motion_parse_change_state(GstElement* element, GstStateChange transition) {
  auto* self = AT_MOTION_PARSE(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) reset_stream(self);
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(at_motion_parse_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) reset_stream(self);
  return ret;
}

static void at_motion_parse_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_MOTION_PARSE(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_LAYOUT: self->layout = g_value_get_enum(value); break;
    case PROP_UNITS: {
      const gchar* s = g_value_get_string(value);
      try {
        self->units_value = at::parseUnits(s ? s : "auto");
        g_free(self->units);
        self->units = g_strdup(s ? s : "auto");
      } catch (const std::exception& e) {
        GST_WARNING_OBJECT(self, "ignoring units: %s", e.what());
        g_warning("motionparse: %s", e.what());
      }
      break;
    }
    case PROP_HEIGHT: self->height = g_value_get_double(value); break;
    case PROP_REST_FRAME: self->rest_frame = g_value_get_enum(value); break;
    case PROP_UP_AXIS: self->up_axis = g_value_get_enum(value); break;
    case PROP_FRAMERATE:
      self->out_fps_n = gst_value_get_fraction_numerator(value);
      self->out_fps_d = gst_value_get_fraction_denominator(value);
      break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void at_motion_parse_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_MOTION_PARSE(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_LAYOUT: g_value_set_enum(value, self->layout); break;
    case PROP_UNITS: g_value_set_string(value, self->units); break;
    case PROP_HEIGHT: g_value_set_double(value, self->height); break;
    case PROP_REST_FRAME: g_value_set_enum(value, self->rest_frame); break;
    case PROP_UP_AXIS: g_value_set_enum(value, self->up_axis); break;
    case PROP_FRAMERATE: gst_value_set_fraction(value, self->out_fps_n, self->out_fps_d); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void at_motion_parse_finalize(GObject* object) {
  auto* self = AT_MOTION_PARSE(object);
  g_free(self->units);
  delete self->head;
  delete self->stream;
  delete self->source_name;
  delete self->window;
  delete self->out_layout;
  G_OBJECT_CLASS(at_motion_parse_parent_class)->finalize(object);
}

static void at_motion_parse_class_init(GstMotionParseClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_motion_parse_set_property;
  gobject_class->get_property = at_motion_parse_get_property;
  gobject_class->finalize = at_motion_parse_finalize;
  element_class->change_state = at_motion_parse_change_state;

  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(gobject_class, PROP_LAYOUT,
      g_param_spec_enum("layout", "Layout", "Joint layout of the output skeletons", AT_TYPE_JOINT_LAYOUT, DEFAULT_LAYOUT, flags));
  g_object_class_install_property(gobject_class, PROP_UNITS,
      g_param_spec_string("units", "Units",
                          "File units: auto (BVH: by measured height; TRC: its header), m, dm, cm, mm, inch, ft, cmu, "
                          "or metres per unit", DEFAULT_UNITS, flags));
  g_object_class_install_property(gobject_class, PROP_HEIGHT,
      g_param_spec_double("height", "Height", "Scale BVH skeletons so their rest stature is this many metres (0 = use units)",
                          0.0, 3.0, DEFAULT_HEIGHT, flags));
  g_object_class_install_property(gobject_class, PROP_REST_FRAME,
      g_param_spec_enum("rest-frame", "Rest frame", "What to do with a rest pose at frame 0", AT_TYPE_REST_FRAME,
                        DEFAULT_REST_FRAME, flags));
  g_object_class_install_property(gobject_class, PROP_UP_AXIS,
      g_param_spec_enum("up-axis", "Up axis", "Which axis of a TRC file points up", AT_TYPE_UP_AXIS, DEFAULT_UP_AXIS, flags));
  g_object_class_install_property(gobject_class, PROP_FRAMERATE,
      gst_param_spec_fraction("framerate", "Frame rate", "Output frame rate, resampled linearly (0/1 = the file's)", 0, 1,
                              1000, 1, 0, 1, flags));

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Motion file parser", "Codec/Parser/Skeleton",
                                        "Parses BVH, TRC and JSON motion files into skeleton streams",
                                        "actiontransfer developers");
  GST_DEBUG_CATEGORY_INIT(motionparse_debug, "motionparse", 0, "motion file parser");
  gst_type_mark_as_plugin_api(AT_TYPE_REST_FRAME, static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(AT_TYPE_UP_AXIS, static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(AT_TYPE_JOINT_LAYOUT, static_cast<GstPluginAPIFlags>(0));
}

static void at_motion_parse_init(GstMotionParse* self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, at_motion_parse_chain);
  gst_pad_set_event_function(self->sinkpad, at_motion_parse_sink_event);
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_pad_set_query_function(self->srcpad, at_motion_parse_src_query);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);

  self->layout = DEFAULT_LAYOUT;
  self->units = g_strdup(DEFAULT_UNITS);
  self->units_value = 0.0;
  self->height = DEFAULT_HEIGHT;
  self->rest_frame = DEFAULT_REST_FRAME;
  self->up_axis = DEFAULT_UP_AXIS;
  self->out_fps_n = 0;
  self->out_fps_d = 1;
  self->head = new std::string();
  self->stream = new std::unique_ptr<at::MotionStream>();
  self->source_name = new std::string("<stream>");
  self->window = new std::deque<at::Skeleton>();
  self->out_layout = new const at::JointLayout*(&at_joint_layout_from_enum(DEFAULT_LAYOUT));
  reset_stream(self);
}
