/* Which feet the source saw planted, carried on skeleton buffers: poseestimate decides it from
 * the image and the world together (heel and toe slow in the image, low over the floor, with
 * hysteresis), which says more than a retargeted ankle's height and speed. skelretarget holds the
 * target's feet by it instead of detecting contacts itself. A process-local meta: a file
 * (motionenc) does not keep it. Copied with the buffer. */
#pragma once

#include <gst/gst.h>

#include "skeleton/foot_contact.h"

G_BEGIN_DECLS

struct AtFootContactsMeta {
  GstMeta meta;
  gboolean planted[2];  // left, right
};

GType at_foot_contacts_meta_api_get_type(void);
#define AT_FOOT_CONTACTS_META_API_TYPE (at_foot_contacts_meta_api_get_type())
const GstMetaInfo* at_foot_contacts_meta_get_info(void);

AtFootContactsMeta* at_buffer_add_foot_contacts_meta(GstBuffer* buffer, const at::FootContacts& contacts);
#define at_buffer_get_foot_contacts_meta(b) \
  (reinterpret_cast<AtFootContactsMeta*>(gst_buffer_get_meta((b), AT_FOOT_CONTACTS_META_API_TYPE)))

G_END_DECLS
