// Helpers for the GStreamer tests: draining a harness, running a launch line to its end.
#pragma once

#include <gst/check/gstharness.h>
#include <gst/gst.h>

#include <string>
#include <vector>

#include <opencv2/core.hpp>

// An RGB image (rows 4-byte aligned, as GStreamer's RGB stride wants) as frame `index` at `fps`.
inline GstBuffer* rgbBuffer(const cv::Mat& rgb, int index, int fps = 30) {
  GstBuffer* b = gst_buffer_new_memdup(rgb.data, rgb.total() * 3);
  GST_BUFFER_PTS(b) = index * GST_SECOND / fps;
  GST_BUFFER_DURATION(b) = GST_SECOND / fps;
  return b;
}

inline std::string videoCaps(const cv::Mat& rgb, int fps = 30) {
  return "video/x-raw,format=RGB,width=" + std::to_string(rgb.cols) + ",height=" + std::to_string(rgb.rows) + ",framerate=" +
         std::to_string(fps) + "/1";
}

inline std::vector<GstBuffer*> pullAll(GstHarness* h) {
  std::vector<GstBuffer*> out;
  while (GstBuffer* b = gst_harness_try_pull(h)) out.push_back(b);
  return out;
}

inline void unrefAll(std::vector<GstBuffer*>& v) {
  for (auto* b : v) gst_buffer_unref(b);
  v.clear();
}

// Runs a gst-launch style description to EOS or error; returns the error message ("" on EOS).
inline std::string runLaunch(const std::string& description, int timeoutSeconds = 60) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(description.c_str(), &err);
  if (!p) {
    std::string m = err ? err->message : "parse failed";
    g_clear_error(&err);
    return m;
  }
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* msg = gst_bus_timed_pop_filtered(bus, timeoutSeconds * GST_SECOND,
                                               static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  std::string result = msg ? "" : "timeout";
  if (msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gst_message_parse_error(msg, &e, nullptr);
    result = e->message;
    g_error_free(e);
  }
  if (msg) gst_message_unref(msg);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return result;
}

