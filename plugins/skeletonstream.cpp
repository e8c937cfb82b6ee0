#include "skeletonstream.h"

#include <cmath>
#include <cstring>
#include <vector>

GType at_joint_layout_get_type(void) {
  static GType type = 0;
  if (g_once_init_enter(&type)) {
    static std::vector<GEnumValue> values;
    for (const at::JointLayout* l : at::allJointLayouts()) {
      const gchar* name = g_intern_string(l->name.c_str());
      values.push_back({static_cast<gint>(values.size()), name, name});
    }
    values.push_back({0, nullptr, nullptr});
    GType t = g_enum_register_static("AtJointLayout", values.data());
    g_once_init_leave(&type, t);
  }
  return type;
}

const at::JointLayout& at_joint_layout_from_enum(gint value) {
  const auto& all = at::allJointLayouts();
  if (value < 0 || value >= static_cast<gint>(all.size())) return *all[0];
  return *all[value];
}

GstCaps* at_skeleton_caps_new(const AtSkeletonFormat& f) {
  return gst_caps_new_simple(AT_SKELETON_MEDIA_TYPE, "layout", G_TYPE_STRING, f.layout->name.c_str(), "joints", G_TYPE_INT,
                             f.layout->size(), "space", G_TYPE_STRING,
                             f.space == at::SkeletonSpace::World ? "world" : "image", "framerate", GST_TYPE_FRACTION,
                             f.fps_n, f.fps_d, nullptr);
}

bool at_skeleton_format_from_caps(const GstCaps* caps, AtSkeletonFormat& f) {
  if (!caps || gst_caps_get_size(caps) < 1) return false;
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  if (!gst_structure_has_name(s, AT_SKELETON_MEDIA_TYPE)) return false;
  const gchar* layout = gst_structure_get_string(s, "layout");
  const gchar* space = gst_structure_get_string(s, "space");
  gint joints = 0;
  if (!layout || !gst_structure_get_int(s, "joints", &joints)) return false;
  f.layout = at::findJointLayout(layout);
  if (!f.layout || f.layout->size() != joints) return false;
  f.space = (space && g_str_equal(space, "image")) ? at::SkeletonSpace::Image : at::SkeletonSpace::World;
  if (!gst_structure_get_fraction(s, "framerate", &f.fps_n, &f.fps_d)) {
    f.fps_n = 0;
    f.fps_d = 1;
  }
  return true;
}

void at_skeleton_buffer_fill(GstBuffer* buffer, const at::Skeleton& s) {
  GstMapInfo map;
  if (!gst_buffer_map(buffer, &map, GST_MAP_WRITE)) return;
  auto* out = reinterpret_cast<float*>(map.data);
  const std::size_t n = std::min<std::size_t>(s.size(), map.size / AT_SKELETON_JOINT_BYTES);
  for (std::size_t j = 0; j < n; ++j) {
    // float32 little-endian: the host order on every platform we build for.
    out[4 * j + 0] = static_cast<float>(s.position[j].x());
    out[4 * j + 1] = static_cast<float>(s.position[j].y());
    out[4 * j + 2] = static_cast<float>(s.position[j].z());
    out[4 * j + 3] = static_cast<float>(s.confidence[j]);
  }
  gst_buffer_unmap(buffer, &map);
}

GstBuffer* at_skeleton_buffer_new(const at::Skeleton& s) {
  GstBuffer* b = gst_buffer_new_allocate(nullptr, static_cast<gsize>(s.size()) * AT_SKELETON_JOINT_BYTES, nullptr);
  at_skeleton_buffer_fill(b, s);
  if (s.empty()) GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_GAP);
  return b;
}

bool at_skeleton_from_buffer(GstBuffer* buffer, const at::JointLayout& layout, at::Skeleton& s, std::string& why) {
  const gsize want = static_cast<gsize>(layout.size()) * AT_SKELETON_JOINT_BYTES;
  if (gst_buffer_get_size(buffer) != want) {
    why = "buffer of " + std::to_string(gst_buffer_get_size(buffer)) + " bytes, layout " + layout.name + " needs " +
          std::to_string(want);
    return false;
  }
  GstMapInfo map;
  if (!gst_buffer_map(buffer, &map, GST_MAP_READ)) {
    why = "cannot map buffer";
    return false;
  }
  s = at::Skeleton(layout);
  const auto* in = reinterpret_cast<const float*>(map.data);
  bool finite = true;
  for (int j = 0; j < layout.size(); ++j) {
    const float* v = in + 4 * j;
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]) || !std::isfinite(v[3])) {
      finite = false;
      s.confidence[j] = 0.0;  // a NaN joint is a missing joint
      continue;
    }
    s.position[j] = Eigen::Vector3d(v[0], v[1], v[2]);
    s.confidence[j] = std::clamp(static_cast<double>(v[3]), 0.0, 1.0);
  }
  gst_buffer_unmap(buffer, &map);
  if (!finite) why = "non-finite joint values (treated as missing joints)";
  return true;
}
