/**
 * SECTION:element-skeletonoverlay
 *
 * Draws what poseestimate found (the AtPoseMeta on each frame) onto the video: bones and
 * landmarks, left warm and right cool, the person mask as a green tint when poseestimate made
 * one, optionally the region the landmark model looked at. Frames without the meta pass as they are.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=demo.mp4 ! decodebin ! videoconvert ! poseestimate mask=blazepose ! skeletonoverlay ! videoconvert ! x264enc ! mp4mux ! filesink location=seen.mp4
 * ]|
 */
#include "gstskeletonoverlay.h"

#include "posemeta.h"

GST_DEBUG_CATEGORY_STATIC(skeletonoverlay_debug);
#define GST_CAT_DEFAULT skeletonoverlay_debug

enum { PROP_0, PROP_MIN_VISIBILITY, PROP_MASK, PROP_REGION };
#define VIDEO_FORMATS "{ RGB, BGR, RGBA, BGRA, RGBx, BGRx }"

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE(VIDEO_FORMATS)));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE(VIDEO_FORMATS)));

G_DEFINE_TYPE(GstSkeletonOverlay, at_skeleton_overlay, GST_TYPE_VIDEO_FILTER);

static GstFlowReturn at_skeleton_overlay_transform_frame_ip(GstVideoFilter* filter, GstVideoFrame* frame) {
  auto* self = AT_SKELETON_OVERLAY(filter);
  const AtPoseMeta* meta = at_buffer_get_pose_meta(frame->buffer);
  if (!meta || !meta->pose) return GST_FLOW_OK;
  const GstVideoFormat fmt = GST_VIDEO_FRAME_FORMAT(frame);
  const int channels = fmt == GST_VIDEO_FORMAT_RGB || fmt == GST_VIDEO_FORMAT_BGR ? 3 : 4;
  cv::Mat image(GST_VIDEO_FRAME_HEIGHT(frame), GST_VIDEO_FRAME_WIDTH(frame), CV_8UC(channels),
                GST_VIDEO_FRAME_PLANE_DATA(frame, 0), GST_VIDEO_FRAME_PLANE_STRIDE(frame, 0));
  at::PoseOverlayStyle style = *self->style;
  style.bgr = fmt == GST_VIDEO_FORMAT_BGR || fmt == GST_VIDEO_FORMAT_BGRA || fmt == GST_VIDEO_FORMAT_BGRx;
  if (meta->people && !meta->people->empty())
    at::drawPeopleOverlay(image, *meta->people, meta->pose->found ? meta->pose->person : 0, style);
  else
    at::drawPoseOverlay(image, *meta->pose, style);
  self->drawn++;
  return GST_FLOW_OK;
}

static void at_skeleton_overlay_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_SKELETON_OVERLAY(object);
  switch (id) {
    case PROP_MIN_VISIBILITY: self->style->minVisibility = g_value_get_double(value); break;
    case PROP_MASK: self->style->mask = g_value_get_boolean(value); break;
    case PROP_REGION: self->style->region = g_value_get_boolean(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_skeleton_overlay_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_SKELETON_OVERLAY(object);
  switch (id) {
    case PROP_MIN_VISIBILITY: g_value_set_double(value, self->style->minVisibility); break;
    case PROP_MASK: g_value_set_boolean(value, self->style->mask); break;
    case PROP_REGION: g_value_set_boolean(value, self->style->region); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_skeleton_overlay_finalize(GObject* object) {
  delete AT_SKELETON_OVERLAY(object)->style;
  G_OBJECT_CLASS(at_skeleton_overlay_parent_class)->finalize(object);
}

static void at_skeleton_overlay_class_init(GstSkeletonOverlayClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_skeleton_overlay_set_property;
  gobject_class->get_property = at_skeleton_overlay_get_property;
  gobject_class->finalize = at_skeleton_overlay_finalize;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = at_skeleton_overlay_transform_frame_ip;
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(gobject_class, PROP_MIN_VISIBILITY,
      g_param_spec_double("min-visibility", "Minimum visibility", "Landmarks less visible than this are not drawn", 0.0,
                          1.0, 0.5, flags));
  g_object_class_install_property(gobject_class, PROP_MASK,
      g_param_spec_boolean("mask", "Mask", "Tint the person mask (poseestimate mask=blazepose or mask=matte)", TRUE, flags));
  g_object_class_install_property(gobject_class, PROP_REGION,
      g_param_spec_boolean("region", "Region", "Outline the region the landmark model looked at", FALSE, flags));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Skeleton overlay", "Filter/Effect/Video",
                                        "Draws the landmarks, bones and mask poseestimate found onto the video",
                                        "actiontransfer developers");
  GST_DEBUG_CATEGORY_INIT(skeletonoverlay_debug, "skeletonoverlay", 0, "pose overlay");
}

static void at_skeleton_overlay_init(GstSkeletonOverlay* self) {
  self->style = new at::PoseOverlayStyle();
  self->drawn = 0;
}
