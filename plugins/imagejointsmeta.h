/* What a camera saw of the skeleton in a buffer, carried on skeleton buffers (the image-joint
 * term of the paper's eq. 10 on the video path): the joints in that camera's pixels, in the
 * buffer's own layout, and the camera that projects the buffer's world onto them (OpenCV model:
 * K, world-to-camera R and t, the frame's size). poseestimate adds it to placed world skeletons;
 * skelretarget moves the camera with the body it retargets (the similarity between the source's
 * joints and its output), so the target's joints still project onto the source's pixels;
 * smplposegen fits its body model to both. A process-local meta: a file (motionenc) does not
 * keep it. Copied with the buffer. */
#pragma once

#include <gst/gst.h>

#include "common/camera.h"
#include "skeleton/skeleton.h"

G_BEGIN_DECLS

struct AtImageJointsMeta {
  GstMeta meta;
  at::Camera* camera;   // owned: the buffer's world -> pixels
  at::Skeleton* image;  // owned: image space, the buffer's layout; confidence 0 where not seen
};

GType at_image_joints_meta_api_get_type(void);
#define AT_IMAGE_JOINTS_META_API_TYPE (at_image_joints_meta_api_get_type())
const GstMetaInfo* at_image_joints_meta_get_info(void);

AtImageJointsMeta* at_buffer_add_image_joints_meta(GstBuffer* buffer, const at::Camera& camera, const at::Skeleton& image);
#define at_buffer_get_image_joints_meta(b) \
  (reinterpret_cast<AtImageJointsMeta*>(gst_buffer_get_meta((b), AT_IMAGE_JOINTS_META_API_TYPE)))

G_END_DECLS
