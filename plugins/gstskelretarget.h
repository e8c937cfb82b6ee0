#pragma once

#include <gst/base/gstbasetransform.h>
#include <gst/gst.h>

#include <memory>
#include <optional>
#include <string>

#include "common/camera.h"
#include "skeleton/retarget.h"
#include "skeletonstream.h"

G_BEGIN_DECLS

#define AT_TYPE_SKEL_RETARGET (at_skel_retarget_get_type())
G_DECLARE_FINAL_TYPE(GstSkelRetarget, at_skel_retarget, AT, SKEL_RETARGET, GstBaseTransform)

#define AT_TYPE_RETARGET_ROOT (at_retarget_root_get_type())
GType at_retarget_root_get_type(void);
#define AT_TYPE_TRAJECTORY_MODE (at_trajectory_mode_get_type())
GType at_trajectory_mode_get_type(void);
#define AT_TYPE_FIXED_POINT (at_fixed_point_get_type())
GType at_fixed_point_get_type(void);

G_END_DECLS

struct AtSkelRetargetSettings {
  std::string target_skeleton;
  gint target_frame = 0;
  std::string bone_lengths;
  std::string target_model;    // a body model file: its rest skeleton is the target
  std::string target_shape;    // shape parameters for target-model
  std::string start_position;  // "x,z" or empty
  std::string target;          // a target profile folder (sets target-model, target-shape, start-position)
  std::optional<Eigen::Vector2d> start_point;
  std::shared_ptr<const at::FloorView> floor_view;  // from target: where its camera sees the whole body
  at::RetargetOptions options;
  std::string error;           // why the last property value was refused
};

struct _GstSkelRetarget {
  GstBaseTransform parent;
  AtSkelRetargetSettings* settings;
  AtSkeletonFormat* format;
  std::unique_ptr<at::Retargeter>* retargeter; /* built for the negotiated layout */
  std::optional<at::BoneLengths>* target;      /* nullopt: the first source frame's own bones */
  std::optional<at::Skeleton>* target_rest;    /* the target's rest skeleton, for branch angles */
  guint64 frames;
  guint64 contact_frames[2];
};
