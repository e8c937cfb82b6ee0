#include "imagejointsmeta.h"

GType at_image_joints_meta_api_get_type(void) {
  static GType type = 0;
  static const gchar* tags[] = {nullptr};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, gst_meta_api_type_register("AtImageJointsMetaAPI", tags));
  return type;
}

static gboolean image_joints_meta_init(GstMeta* meta, gpointer, GstBuffer*) {
  auto* m = reinterpret_cast<AtImageJointsMeta*>(meta);
  m->camera = nullptr;
  m->image = nullptr;
  return TRUE;
}

static void image_joints_meta_free(GstMeta* meta, GstBuffer*) {
  auto* m = reinterpret_cast<AtImageJointsMeta*>(meta);
  delete m->camera;
  delete m->image;
  m->camera = nullptr;
  m->image = nullptr;
}

static gboolean image_joints_meta_transform(GstBuffer* dest, GstMeta* meta, GstBuffer*, GQuark type, gpointer) {
  auto* m = reinterpret_cast<AtImageJointsMeta*>(meta);
  if (m->camera && m->image && GST_META_TRANSFORM_IS_COPY(type)) at_buffer_add_image_joints_meta(dest, *m->camera, *m->image);
  return TRUE;
}

const GstMetaInfo* at_image_joints_meta_get_info(void) {
  static const GstMetaInfo* info = nullptr;
  if (g_once_init_enter(&info)) {
    const GstMetaInfo* mi = gst_meta_register(AT_IMAGE_JOINTS_META_API_TYPE, "AtImageJointsMeta", sizeof(AtImageJointsMeta),
                                              image_joints_meta_init, image_joints_meta_free, image_joints_meta_transform);
    g_once_init_leave(&info, mi);
  }
  return info;
}

AtImageJointsMeta* at_buffer_add_image_joints_meta(GstBuffer* buffer, const at::Camera& camera, const at::Skeleton& image) {
  auto* m = reinterpret_cast<AtImageJointsMeta*>(gst_buffer_add_meta(buffer, at_image_joints_meta_get_info(), nullptr));
  if (m) {
    m->camera = new at::Camera(camera);
    m->image = new at::Skeleton(image);
  }
  return m;
}
