/* The body-pose stream (DESIGN.md "Stream formats"), defined once for every element:
 *   application/x-body-pose, model=(string)makehuman-hm08, shapes=(int)9, framerate=(fraction)120/1
 * one buffer per frame, float32 little-endian, in this order:
 *   shapes x shape parameter (the model's named parameters, in the model's order)
 *   24 x 3   axis-angle rotation per smpl-24 joint, relative to its parent (SMPL's theta)
 *   3        root translation (metres)
 *   24 x 3   the model's posed joint positions (world, metres), for consumers without the model
 * A frame where the input had no person carries the last pose and the GAP flag.
 */
#pragma once

#include <gst/gst.h>

#include <string>
#include <vector>

#include "body/body_model.h"

#define AT_BODY_POSE_MEDIA_TYPE "application/x-body-pose"
#define AT_BODY_POSE_CAPS AT_BODY_POSE_MEDIA_TYPE ", shapes=(int)[0,512], framerate=(fraction)[0/1,MAX]"

struct AtBodyPoseFrame {
  std::vector<double> shape;
  at::BodyPose rotations = at::restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  at::JointPositions joints{};
};

inline gsize at_body_pose_buffer_size(int shapes) { return static_cast<gsize>(shapes + 3 * 24 + 3 + 3 * 24) * 4; }

/* The body model elements use unless told: $ACTIONTRANSFER_MODEL, else the one the build made. */
std::string at_default_body_model_path();

GstCaps* at_body_pose_caps_new(const std::string& model, int shapes, gint fps_n, gint fps_d);
/* Reads model name, shape count and frame rate from fixed caps. */
bool at_body_pose_format_from_caps(const GstCaps* caps, std::string& model, int& shapes, gint& fps_n, gint& fps_d);
GstBuffer* at_body_pose_buffer_new(const AtBodyPoseFrame& f);
bool at_body_pose_from_buffer(GstBuffer* buffer, int shapes, AtBodyPoseFrame& f);
