#include "bodyposestream.h"

#include <cmath>

GstCaps* at_body_pose_caps_new(const std::string& model, int shapes, gint fps_n, gint fps_d) {
  return gst_caps_new_simple(AT_BODY_POSE_MEDIA_TYPE, "model", G_TYPE_STRING, model.c_str(), "shapes", G_TYPE_INT, shapes,
                             "framerate", GST_TYPE_FRACTION, fps_n, fps_d, nullptr);
}

bool at_body_pose_format_from_caps(const GstCaps* caps, std::string& model, int& shapes, gint& fps_n, gint& fps_d) {
  if (!caps || gst_caps_get_size(caps) < 1) return false;
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  if (!gst_structure_has_name(s, AT_BODY_POSE_MEDIA_TYPE)) return false;
  const gchar* m = gst_structure_get_string(s, "model");
  if (!m || !gst_structure_get_int(s, "shapes", &shapes)) return false;
  model = m;
  if (!gst_structure_get_fraction(s, "framerate", &fps_n, &fps_d)) fps_n = 0, fps_d = 1;
  return true;
}

GstBuffer* at_body_pose_buffer_new(const AtBodyPoseFrame& f) {
  const int k = static_cast<int>(f.shape.size());
  GstBuffer* b = gst_buffer_new_allocate(nullptr, at_body_pose_buffer_size(k), nullptr);
  GstMapInfo map;
  gst_buffer_map(b, &map, GST_MAP_WRITE);
  auto* o = reinterpret_cast<float*>(map.data);
  for (int i = 0; i < k; ++i) *o++ = static_cast<float>(f.shape[i]);
  for (const auto& r : f.rotations)
    for (int c = 0; c < 3; ++c) *o++ = static_cast<float>(r[c]);
  for (int c = 0; c < 3; ++c) *o++ = static_cast<float>(f.translation[c]);
  for (const auto& j : f.joints)
    for (int c = 0; c < 3; ++c) *o++ = static_cast<float>(j[c]);
  gst_buffer_unmap(b, &map);
  return b;
}

bool at_body_pose_from_buffer(GstBuffer* buffer, int shapes, AtBodyPoseFrame& f) {
  if (gst_buffer_get_size(buffer) != at_body_pose_buffer_size(shapes)) return false;
  GstMapInfo map;
  if (!gst_buffer_map(buffer, &map, GST_MAP_READ)) return false;
  const auto* in = reinterpret_cast<const float*>(map.data);
  bool finite = true;
  for (gsize i = 0; i < map.size / 4; ++i) finite &= std::isfinite(in[i]);
  f.shape.assign(in, in + shapes);
  in += shapes;
  for (auto& r : f.rotations) r = Eigen::Vector3d(in[0], in[1], in[2]), in += 3;
  f.translation = Eigen::Vector3d(in[0], in[1], in[2]);
  in += 3;
  for (auto& j : f.joints) j = Eigen::Vector3d(in[0], in[1], in[2]), in += 3;
  gst_buffer_unmap(buffer, &map);
  return finite;
}
