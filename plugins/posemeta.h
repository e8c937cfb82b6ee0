/* What poseestimate found in a video frame, carried on the frame (GStreamer 1.22 has no analytics
 * meta library yet): the BlazePose landmarks in frame pixels with visibility, the world landmarks
 * in metres, the region the model looked at, the person mask (when asked for). Copied with the
 * buffer; dropped when a transform changes the frame's geometry. */
#pragma once

#include <gst/gst.h>

#include <vector>

#include "perception/blazepose.h"

G_BEGIN_DECLS

struct AtPoseMeta {
  GstMeta meta;
  at::PoseLandmarks* pose;                  // owned: the chosen person (found = false when not seen)
  std::vector<at::PoseLandmarks>* people;   // owned: everybody tracked in the frame, with their `person` numbers
};

GType at_pose_meta_api_get_type(void);
#define AT_POSE_META_API_TYPE (at_pose_meta_api_get_type())
const GstMetaInfo* at_pose_meta_get_info(void);

AtPoseMeta* at_buffer_add_pose_meta(GstBuffer* buffer, const at::PoseLandmarks& pose,
                                    const std::vector<at::PoseLandmarks>& people = {});
#define at_buffer_get_pose_meta(b) (reinterpret_cast<AtPoseMeta*>(gst_buffer_get_meta((b), AT_POSE_META_API_TYPE)))

G_END_DECLS
