/* Embedding actiontransfer in a C application: the application computes skeletons itself (here a
 * figure waving its arms), feeds them through appsrc as a skeleton stream, and takes the rendered
 * body back as RGBA frames through appsink; errors on the bus end it with the element's message.
 *
 *   skeletons_to_frames [FRAMES [OUT.ppm]]     (GST_PLUGIN_PATH=build/plugins, or meson install)
 *
 * The graph, built with the GStreamer API:
 *   appsrc ! skelretarget target-model=default ! smplposegen ! smplrender ! video/x-raw,RGBA ! appsink
 * skelretarget gives the figure the body model's bones (any skeleton of the layout will do). */
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "skeletonstream_caps.h"

enum { kWidth = 320, kHeight = 240, kFps = 30 };

/* A standing figure in metres (+Y up, facing +Z), smpl-24 order; the arms swing with `phase`. */
static void figure(double phase, float joints[AT_SMPL24_JOINTS][4]) {
  static const float rest[AT_SMPL24_JOINTS][3] = {
      {0, 0.95f, 0},       {0.09f, 0.88f, 0},  {-0.09f, 0.88f, 0}, {0, 1.05f, 0},      {0.1f, 0.5f, 0.02f},
      {-0.1f, 0.5f, 0.02f}, {0, 1.18f, 0},     {0.1f, 0.08f, 0},   {-0.1f, 0.08f, 0},  {0, 1.3f, 0},
      {0.1f, 0.02f, 0.12f}, {-0.1f, 0.02f, 0.12f}, {0, 1.5f, 0},   {0.08f, 1.42f, 0},  {-0.08f, 1.42f, 0},
      {0, 1.62f, 0.02f},    {0.18f, 1.42f, 0},  {-0.18f, 1.42f, 0}, {0.2f, 1.15f, 0},   {-0.2f, 1.15f, 0},
      {0.2f, 0.9f, 0.02f},  {-0.2f, 0.9f, 0.02f}, {0.2f, 0.82f, 0.03f}, {-0.2f, 0.82f, 0.03f}};
  const double lift = 1.2 * (0.5 + 0.5 * sin(phase)); /* radians the arms rise from hanging */
  for (int j = 0; j < AT_SMPL24_JOINTS; ++j) {
    joints[j][0] = rest[j][0], joints[j][1] = rest[j][1], joints[j][2] = rest[j][2], joints[j][3] = 1.0f;
  }
  /* Elbows, wrists and hands (18..23) turn about their shoulder (16, 17) in the body's plane. */
  for (int j = 18; j < AT_SMPL24_JOINTS; ++j) {
    const int shoulder = 16 + (j % 2);
    const double side = j % 2 ? -1.0 : 1.0;
    const double dx = rest[j][0] - rest[shoulder][0], dy = rest[j][1] - rest[shoulder][1];
    const double c = cos(side * lift), s = sin(side * lift);
    joints[j][0] = (float)(rest[shoulder][0] + c * dx - s * dy);
    joints[j][1] = (float)(rest[shoulder][1] + s * dx + c * dy);
  }
}

/* The first error on the bus, if any (its message and the element that posted it). */
static int check_bus(GstElement* pipeline) {
  GstBus* bus = gst_element_get_bus(pipeline);
  GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  gst_object_unref(bus);
  if (!m) return 0;
  GError* error = NULL;
  gchar* debug = NULL;
  gst_message_parse_error(m, &error, &debug);
  fprintf(stderr, "skeletons_to_frames: %s: %s\n", GST_OBJECT_NAME(GST_MESSAGE_SRC(m)), error->message);
  g_clear_error(&error);
  g_free(debug);
  gst_message_unref(m);
  return 1;
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  const int frames = argc > 1 ? atoi(argv[1]) : 30;
  const char* picture = argc > 2 ? argv[2] : NULL;
  if (frames < 1) {
    fprintf(stderr, "usage: skeletons_to_frames [FRAMES [OUT.ppm]]\n");
    return 2;
  }
  GstElement* pipeline = gst_pipeline_new("embed");
  GstElement* src = gst_element_factory_make("appsrc", "skeletons");
  GstElement* retarget = gst_element_factory_make("skelretarget", NULL);
  GstElement* posegen = gst_element_factory_make("smplposegen", NULL);
  GstElement* render = gst_element_factory_make("smplrender", NULL);
  GstElement* sink = gst_element_factory_make("appsink", "frames");
  if (!src || !retarget || !posegen || !render || !sink) {
    fprintf(stderr, "skeletons_to_frames: the actiontransfer elements are not found (set GST_PLUGIN_PATH)\n");
    return 1;
  }
  /* Caps for what we push: smpl-24 world skeletons at 30 frames a second. */
  gchar* caps_text = g_strdup_printf(AT_SKELETON_MEDIA_TYPE ", layout=(string)smpl-24, joints=(int)%d, space=(string)world, "
                                     "framerate=(fraction)%d/1", AT_SMPL24_JOINTS, kFps);
  GstCaps* caps = gst_caps_from_string(caps_text);
  g_free(caps_text);
  g_object_set(src, "caps", caps, "format", GST_FORMAT_TIME, "block", TRUE, NULL);
  gst_caps_unref(caps);
  g_object_set(retarget, "target-model", "default", NULL);
  /* ACTIONTRANSFER_EXAMPLE_MODEL: a body model to use (a wrong one shows the error path). */
  if (g_getenv("ACTIONTRANSFER_EXAMPLE_MODEL")) g_object_set(posegen, "model", g_getenv("ACTIONTRANSFER_EXAMPLE_MODEL"), NULL);
  GstCaps* rgba = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "RGBA", "width", G_TYPE_INT, kWidth, "height",
                                      G_TYPE_INT, kHeight, NULL);
  g_object_set(sink, "caps", rgba, "sync", FALSE, NULL);
  gst_caps_unref(rgba);
  gst_bin_add_many(GST_BIN(pipeline), src, retarget, posegen, render, sink, NULL);
  if (!gst_element_link_many(src, retarget, posegen, render, sink, NULL)) {
    fprintf(stderr, "skeletons_to_frames: cannot link the graph\n");
    return 1;
  }
  if (gst_element_set_state(pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    check_bus(pipeline);
    fprintf(stderr, "skeletons_to_frames: the graph does not start\n");
    gst_element_set_state(pipeline, GST_STATE_NULL);
    gst_object_unref(pipeline);
    return 1;
  }
  int status = 0, pulled = 0;
  long covered = 0;
  for (int i = 0; i < frames && !status; ++i) {
    float joints[AT_SMPL24_JOINTS][4];
    figure(2.0 * G_PI * i / frames, joints);
    GstBuffer* b = gst_buffer_new_memdup(joints, sizeof joints);
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(i, GST_SECOND, kFps);
    GST_BUFFER_DURATION(b) = GST_SECOND / kFps;
    if (gst_app_src_push_buffer(GST_APP_SRC(src), b) != GST_FLOW_OK) status = 1;
    /* One frame out for each skeleton in: count the body's pixels, keep the middle one. */
    GstSample* sample = status ? NULL : gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 30 * GST_SECOND);
    if (!sample) {
      status = 1;
      break;
    }
    GstMapInfo map;
    GstBuffer* frame = gst_sample_get_buffer(sample);
    if (gst_buffer_map(frame, &map, GST_MAP_READ)) {
      long body = 0;
      for (gsize p = 3; p < map.size; p += 4) body += map.data[p] > 0;
      covered += body;
      if (picture && i == frames / 2) {
        FILE* f = fopen(picture, "wb");
        if (f) {
          fprintf(f, "P6\n%d %d\n255\n", kWidth, kHeight);
          for (gsize p = 0; p + 3 < map.size; p += 4) fwrite(map.data + p, 1, 3, f);
          fclose(f);
        }
      }
      gst_buffer_unmap(frame, &map);
    }
    gst_sample_unref(sample);
    ++pulled;
  }
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  status |= check_bus(pipeline);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(pipeline);
  if (status) {
    fprintf(stderr, "skeletons_to_frames: stopped after %d of %d frames\n", pulled, frames);
    return 1;
  }
  printf("%d skeletons in, %d frames out, the body on %.1f%% of the picture on average\n", frames, pulled,
         100.0 * covered / ((double)pulled * kWidth * kHeight));
  return 0;
}
