#include "posemeta.h"

#include <gst/video/video.h>

GType at_pose_meta_api_get_type(void) {
  static GType type = 0;
  static const gchar* tags[] = {GST_META_TAG_VIDEO_STR, nullptr};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, gst_meta_api_type_register("AtPoseMetaAPI", tags));
  return type;
}

static gboolean pose_meta_init(GstMeta* meta, gpointer, GstBuffer*) {
  reinterpret_cast<AtPoseMeta*>(meta)->pose = nullptr;
  reinterpret_cast<AtPoseMeta*>(meta)->people = nullptr;
  return TRUE;
}

static void pose_meta_free(GstMeta* meta, GstBuffer*) {
  auto* m = reinterpret_cast<AtPoseMeta*>(meta);
  delete m->pose;
  delete m->people;
  m->pose = nullptr;
  m->people = nullptr;
}

static gboolean pose_meta_transform(GstBuffer* dest, GstMeta* meta, GstBuffer*, GQuark type, gpointer data) {
  auto* m = reinterpret_cast<AtPoseMeta*>(meta);
  if (!m->pose) return TRUE;
  /* Pixel positions only hold on the same frame: plain copies keep the meta, scaling drops it. */
  if (GST_META_TRANSFORM_IS_COPY(type)) {
    const auto* copy = static_cast<GstMetaTransformCopy*>(data);
    if (!copy->region) at_buffer_add_pose_meta(dest, *m->pose, m->people ? *m->people : std::vector<at::PoseLandmarks>{});
  }
  return TRUE;
}

const GstMetaInfo* at_pose_meta_get_info(void) {
  static const GstMetaInfo* info = nullptr;
  if (g_once_init_enter(&info)) {
    const GstMetaInfo* mi = gst_meta_register(AT_POSE_META_API_TYPE, "AtPoseMeta", sizeof(AtPoseMeta), pose_meta_init,
                                              pose_meta_free, pose_meta_transform);
    g_once_init_leave(&info, mi);
  }
  return info;
}

AtPoseMeta* at_buffer_add_pose_meta(GstBuffer* buffer, const at::PoseLandmarks& pose,
                                    const std::vector<at::PoseLandmarks>& people) {
  auto* m = reinterpret_cast<AtPoseMeta*>(gst_buffer_add_meta(buffer, at_pose_meta_get_info(), nullptr));
  if (m) {
    m->pose = new at::PoseLandmarks(pose);
    m->people = new std::vector<at::PoseLandmarks>(people);
  }
  return m;
}
