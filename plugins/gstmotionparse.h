#pragma once

#include <gst/gst.h>

#include <memory>
#include <string>
#include <deque>

#include "motion/motion_stream.h"

G_BEGIN_DECLS

#define AT_TYPE_MOTION_PARSE (at_motion_parse_get_type())
G_DECLARE_FINAL_TYPE(GstMotionParse, at_motion_parse, AT, MOTION_PARSE, GstElement)

#define AT_TYPE_REST_FRAME (at_rest_frame_get_type())
GType at_rest_frame_get_type(void);
#define AT_TYPE_UP_AXIS (at_up_axis_get_type())
GType at_up_axis_get_type(void);

G_END_DECLS

struct _GstMotionParse {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;

  /* properties */
  gint layout;
  gchar* units;
  gdouble units_value; /* metres per unit, 0 = auto */
  gdouble height;
  gint rest_frame;
  gint up_axis;
  gint out_fps_n, out_fps_d; /* 0/1: the file's rate */

  /* stream state */
  std::string* head;                    /* first bytes, until the format is known */
  std::unique_ptr<at::MotionStream>* stream;
  std::string* source_name;
  gboolean started;                     /* caps + segment sent */
  gboolean stopped;                     /* a push failed: the rest of the input is ignored */
  guint64 frames_in;                    /* frames read from the file */
  guint64 frames_out;                   /* buffers pushed */
  gint fps_n, fps_d;                    /* output rate */
  gint resample_n, resample_d;          /* rate to resample to (0/1: none) */
  const at::JointLayout** out_layout;   /* layout of this stream's frames */
  std::deque<at::Skeleton>* window;     /* source frames kept for resampling */
  guint64 window_first;                 /* source index of window->front() */
  gdouble in_fps;
};
