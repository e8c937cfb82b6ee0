#include "rate_preference.h"

GstCaps* at_caps_preferring_downstream_rate(GstPad* srcpad, GstCaps* templ, GstCaps* filter) {
  GstCaps* result = gst_caps_new_empty();
  GstCaps* peer = gst_pad_peer_query_caps(srcpad, nullptr);
  if (peer && !gst_caps_is_any(peer)) {
    for (guint i = 0; i < gst_caps_get_size(peer); ++i) {
      const GValue* rate = gst_structure_get_value(gst_caps_get_structure(peer, i), "framerate");
      if (!rate || !GST_VALUE_HOLDS_FRACTION(rate) || gst_value_get_fraction_numerator(rate) <= 0) continue;
      GstCaps* at = gst_caps_copy(templ);
      for (guint k = 0; k < gst_caps_get_size(at); ++k) gst_structure_set_value(gst_caps_get_structure(at, k), "framerate", rate);
      result = gst_caps_merge(result, at);
    }
  }
  if (peer) gst_caps_unref(peer);
  result = gst_caps_merge(result, gst_caps_copy(templ));
  if (filter) {
    GstCaps* filtered = gst_caps_intersect_full(filter, result, GST_CAPS_INTERSECT_FIRST);
    gst_caps_unref(result);
    result = filtered;
  }
  return result;
}

gboolean at_answer_caps_query_with_downstream_rate(GstPad* sinkpad, GstPad* srcpad, GstQuery* query) {
  GstCaps* filter = nullptr;
  gst_query_parse_caps(query, &filter);
  GstCaps* templ = gst_pad_get_pad_template_caps(sinkpad);
  GstCaps* result = at_caps_preferring_downstream_rate(srcpad, templ, filter);
  gst_caps_unref(templ);
  gst_query_set_caps_result(query, result);
  gst_caps_unref(result);
  return TRUE;
}

GstCaps* at_caps_taking_rate_first(GstCaps* peer, gint fps_n, gint fps_d) {
  GstCaps* own = gst_caps_new_empty();
  GstCaps* others = gst_caps_new_empty();
  for (guint i = 0; i < gst_caps_get_size(peer); ++i) {
    GstStructure* s = gst_structure_copy(gst_caps_get_structure(peer, i));
    const GValue* rate = gst_structure_get_value(s, "framerate");
    GValue mine = G_VALUE_INIT;
    g_value_init(&mine, GST_TYPE_FRACTION);
    gst_value_set_fraction(&mine, fps_n, fps_d);
    const bool takes = fps_d > 0 && (!rate || gst_value_intersect(nullptr, rate, &mine));
    g_value_unset(&mine);
    gst_caps_append_structure(takes ? own : others, s);
  }
  gst_caps_append(own, others);
  return own;
}
