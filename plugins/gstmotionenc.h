#pragma once

#include <gst/gst.h>

#include <memory>
#include <string>

#include "motion/bvh.h"
#include "skeletonstream.h"

G_BEGIN_DECLS

#define AT_TYPE_MOTION_ENC (at_motion_enc_get_type())
G_DECLARE_FINAL_TYPE(GstMotionEnc, at_motion_enc, AT, MOTION_ENC, GstElement)

#define AT_TYPE_MOTION_FILE_FORMAT (at_motion_file_format_get_type())
GType at_motion_file_format_get_type(void);

G_END_DECLS

struct _GstMotionEnc {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;

  gint format; /* property: json or bvh */

  AtSkeletonFormat* in;
  gboolean body_pose;   /* the input is application/x-body-pose */
  gint pose_shapes;
  std::string* pose_model;
  gboolean have_format;
  gboolean started;
  guint64 frames;
  guint64 bytes_out;
  std::unique_ptr<at::BvhWriter>* bvh;
  /* BVH has its frame count in the header. Seekable downstream (filesink): the header goes out
   * first with a padded count that is rewritten at EOS. Otherwise the lines wait for EOS. */
  gboolean bvh_seekable;
  guint64 bvh_count_offset; /* byte offset of the frame count in the output */
  std::string* bvh_motion;
};
