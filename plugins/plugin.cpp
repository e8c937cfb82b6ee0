/* The actiontransfer GStreamer plugin: its elements and the typefinders for motion files. */
#include <gst/gst.h>

#include <cstdlib>
#include <cstring>

#include <opencv2/core/utils/logger.hpp>

#include "plugin.h"
#include "gstmotionenc.h"
#include "gstmotionparse.h"
#include "gstposeestimate.h"
#include "gstskeletonoverlay.h"
#include "gstuvtexturefuse.h"
#include "gstskelretarget.h"
#include "gstsmplposegen.h"
#include "gstsmplrender.h"

#ifndef PACKAGE_VERSION
#define PACKAGE_VERSION "0.1.0"
#endif

/* Skips leading whitespace (and a UTF-8 byte order mark) and compares a keyword. */
static gboolean starts_with_keyword(GstTypeFind* tf, const char* keyword) {
  const guint8* data = gst_type_find_peek(tf, 0, 64);
  guint avail = 64;
  if (!data) {
    const guint64 len = gst_type_find_get_length(tf);
    if (len == 0 || len > 64) return FALSE;
    avail = static_cast<guint>(len);
    data = gst_type_find_peek(tf, 0, avail);
    if (!data) return FALSE;
  }
  guint i = 0;
  if (avail >= 3 && data[0] == 0xEF && data[1] == 0xBB && data[2] == 0xBF) i = 3;
  while (i < avail && (data[i] == ' ' || data[i] == '\t' || data[i] == '\r' || data[i] == '\n')) ++i;
  const guint n = static_cast<guint>(strlen(keyword));
  return i + n <= avail && memcmp(data + i, keyword, n) == 0;
}

static void bvh_type_find(GstTypeFind* tf, gpointer) {
  if (starts_with_keyword(tf, "HIERARCHY"))
    gst_type_find_suggest_empty_simple(tf, GST_TYPE_FIND_MAXIMUM, "application/x-bvh");
}

static void trc_type_find(GstTypeFind* tf, gpointer) {
  if (starts_with_keyword(tf, "PathFileType"))
    gst_type_find_suggest_empty_simple(tf, GST_TYPE_FIND_MAXIMUM, "application/x-trc");
}

gboolean actiontransfer_plugin_init(GstPlugin* plugin) {
  /* OpenCV's own log lines ("[ WARN:0@0.1] global ... imread_(...)") are not for the user: every
     problem they signal reaches the application as the element's error, naming the file. They
     are shown when asked for: OPENCV_LOG_LEVEL, or GST_DEBUG set to anything. */
  if (!std::getenv("OPENCV_LOG_LEVEL") && !std::getenv("GST_DEBUG"))
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  gboolean ok = TRUE;
  ok &= gst_element_register(plugin, "motionparse", GST_RANK_PRIMARY, AT_TYPE_MOTION_PARSE);
  ok &= gst_element_register(plugin, "motionenc", GST_RANK_NONE, AT_TYPE_MOTION_ENC);
  ok &= gst_element_register(plugin, "skelretarget", GST_RANK_NONE, AT_TYPE_SKEL_RETARGET);
  ok &= gst_element_register(plugin, "smplposegen", GST_RANK_NONE, AT_TYPE_SMPL_POSE_GEN);
  ok &= gst_element_register(plugin, "smplrender", GST_RANK_NONE, AT_TYPE_SMPL_RENDER);
  ok &= gst_element_register(plugin, "poseestimate", GST_RANK_NONE, AT_TYPE_POSE_ESTIMATE);
  ok &= gst_element_register(plugin, "skeletonoverlay", GST_RANK_NONE, AT_TYPE_SKELETON_OVERLAY);
  ok &= gst_element_register(plugin, "uvtexturefuse", GST_RANK_NONE, AT_TYPE_UV_TEXTURE_FUSE);
  ok &= gst_type_find_register(plugin, "application/x-bvh", GST_RANK_PRIMARY, bvh_type_find, "bvh", nullptr, nullptr, nullptr);
  ok &= gst_type_find_register(plugin, "application/x-trc", GST_RANK_PRIMARY, trc_type_find, "trc", nullptr, nullptr, nullptr);
  return ok;
}

gboolean actiontransfer_register_static(void) {
  return gst_plugin_register_static(GST_VERSION_MAJOR, GST_VERSION_MINOR, "actiontransfer",
                                    "Motion transfer onto a target person through a 3D body model",
                                    actiontransfer_plugin_init, PACKAGE_VERSION, "MIT/X11", "actiontransfer", "actiontransfer",
                                    "https://example.invalid/actiontransfer");
}
