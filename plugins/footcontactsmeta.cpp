#include "footcontactsmeta.h"

GType at_foot_contacts_meta_api_get_type(void) {
  static GType type = 0;
  static const gchar* tags[] = {nullptr};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, gst_meta_api_type_register("AtFootContactsMetaAPI", tags));
  return type;
}

static gboolean foot_contacts_meta_init(GstMeta* meta, gpointer, GstBuffer*) {
  auto* m = reinterpret_cast<AtFootContactsMeta*>(meta);
  m->planted[0] = m->planted[1] = FALSE;
  return TRUE;
}

static gboolean foot_contacts_meta_transform(GstBuffer* dest, GstMeta* meta, GstBuffer*, GQuark type, gpointer) {
  auto* m = reinterpret_cast<AtFootContactsMeta*>(meta);
  if (GST_META_TRANSFORM_IS_COPY(type)) {
    at::FootContacts c;
    c.planted = {m->planted[0] != FALSE, m->planted[1] != FALSE};
    at_buffer_add_foot_contacts_meta(dest, c);
  }
  return TRUE;
}

const GstMetaInfo* at_foot_contacts_meta_get_info(void) {
  static const GstMetaInfo* info = nullptr;
  if (g_once_init_enter(&info)) {
    const GstMetaInfo* mi = gst_meta_register(AT_FOOT_CONTACTS_META_API_TYPE, "AtFootContactsMeta", sizeof(AtFootContactsMeta),
                                              foot_contacts_meta_init, nullptr, foot_contacts_meta_transform);
    g_once_init_leave(&info, mi);
  }
  return info;
}

AtFootContactsMeta* at_buffer_add_foot_contacts_meta(GstBuffer* buffer, const at::FootContacts& contacts) {
  auto* m = reinterpret_cast<AtFootContactsMeta*>(gst_buffer_add_meta(buffer, at_foot_contacts_meta_get_info(), nullptr));
  if (m) {
    m->planted[0] = contacts.planted[0];
    m->planted[1] = contacts.planted[1];
  }
  return m;
}
