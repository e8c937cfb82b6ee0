/* The skeleton stream (DESIGN.md "Stream formats"), defined once for every element:
 *   application/x-skeleton, layout=(string)smpl-24, joints=(int)24, space=(string)world,
 *   framerate=(fraction)120/1
 * one buffer per frame: joints x {x, y, z, confidence} float32 little-endian. World space in
 * metres (+Y up), image space in pixels. A frame without a person has all confidences 0 and
 * the GAP flag.
 */
#pragma once

#include <gst/gst.h>

#include <string>

#include "skeleton/skeleton.h"

#include "skeletonstream_caps.h"  /* the caps and the buffer layout, also for C */

G_BEGIN_DECLS

/* The joint layouts as a GEnum, for layout properties (nicks are the layout names). */
#define AT_TYPE_JOINT_LAYOUT (at_joint_layout_get_type())
GType at_joint_layout_get_type(void);
const at::JointLayout& at_joint_layout_from_enum(gint value);

G_END_DECLS

struct AtSkeletonFormat {
  const at::JointLayout* layout = nullptr;
  at::SkeletonSpace space = at::SkeletonSpace::World;
  gint fps_n = 0;
  gint fps_d = 1;
};

GstCaps* at_skeleton_caps_new(const AtSkeletonFormat& format);
/* Reads layout, space and framerate from fixed caps; false when they are not a valid skeleton
 * stream (unknown layout, joints not matching the layout). */
bool at_skeleton_format_from_caps(const GstCaps* caps, AtSkeletonFormat& format);

GstBuffer* at_skeleton_buffer_new(const at::Skeleton& s);
/* Writes positions and confidences into a writable buffer of the right size. */
void at_skeleton_buffer_fill(GstBuffer* buffer, const at::Skeleton& s);
/* Reads a buffer; false (with a reason) when its size does not match the layout or it holds
 * non-finite values. */
bool at_skeleton_from_buffer(GstBuffer* buffer, const at::JointLayout& layout, at::Skeleton& s, std::string& why);
