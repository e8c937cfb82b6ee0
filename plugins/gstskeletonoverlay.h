#pragma once

#include <gst/gst.h>
#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>

#include "render/pose_overlay.h"

G_BEGIN_DECLS
#define AT_TYPE_SKELETON_OVERLAY (at_skeleton_overlay_get_type())
G_DECLARE_FINAL_TYPE(GstSkeletonOverlay, at_skeleton_overlay, AT, SKELETON_OVERLAY, GstVideoFilter)
G_END_DECLS

struct _GstSkeletonOverlay {
  GstVideoFilter parent;
  at::PoseOverlayStyle* style;
  guint64 drawn;
};
