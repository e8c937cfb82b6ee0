#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <deque>
#include <memory>
#include <string>

#include "perception/blazepose.h"
#include "perception/left_right.h"
#include "perception/monocular_trajectory.h"
#include "perception/people_tracker.h"
#include "perception/person_matter.h"
#include "processing_latency.h"
#include "skeletonstream.h"

G_BEGIN_DECLS
#define AT_TYPE_POSE_ESTIMATE (at_pose_estimate_get_type())
G_DECLARE_FINAL_TYPE(GstPoseEstimate, at_pose_estimate, AT, POSE_ESTIMATE, GstElement)
G_END_DECLS

/* Where the converted pose models are unless a property says: $ACTIONTRANSFER_POSE_MODELS, else the build's. */
std::string at_default_pose_model_dir();

enum { AT_POSE_MASK_NONE = 0, AT_POSE_MASK_BLAZEPOSE = 1, AT_POSE_MASK_MATTE = 2 };

struct AtPoseEstimateSettings {
  at::BlazePoseVariant variant = at::BlazePoseVariant::Full;
  std::string model_dir;       // empty: ACTIONTRANSFER_POSE_MODELS or the build's
  double min_confidence = 0.5;
  bool smoothing = true;
  bool tracking = true;        // false: each frame detected afresh (photos)
  gint mask = 0;               // AT_POSE_MASK_*: none, BlazePose's, the matte
  gint layout = 0;             // AT_TYPE_JOINT_LAYOUT value for the skeleton output
  at::SkeletonSpace space = at::SkeletonSpace::World;
  bool trajectory = true;      // world skeletons placed in the world (false: hips-centred)
  std::string calibration;     // a calibration file (TOML), with `camera`
  std::string camera;          // that file's camera which filmed the video
  bool calibration_z_up = true;
  double fov = at::kDefaultDiagonalFovDegrees;  // diagonal, degrees, without a calibration
  std::string person = "largest";  // whom the skeleton stream follows (at::PersonChoice)
  int max_people = 4;              // tracked at once
  bool split_detection = false;    // a detection frame does not also run the landmark model
  guint trajectory_lag_ms = 100;   // world frames held this long, their path smoothed with the frames after
};

/* A frame held while the trajectory's lag passes: what its output buffer needs. */
struct AtHeldFrame {
  GstClockTime pts, dts, duration;
  guint64 offset, offset_end;
  guint flags;
  at::PoseLandmarks pose;  // without its mask
  guint64 frame;
};

struct _GstPoseEstimate {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  AtPoseEstimateSettings* settings;
  std::unique_ptr<at::PoseTracker>* tracker;           // tracking=false: each frame on its own
  std::unique_ptr<at::PeopleTracker>* people;          // tracking=true: everybody, one chosen
  std::unique_ptr<at::PersonMatter>* matter;           // mask=matte, when its model is there
  int chosen;                                          // the identity the last frame followed
  at::LeftRightGuard* left_right;                      // the chosen person's left and right kept apart
  at::LegSwapGuard* legs;                              // ... and the feet
  std::unique_ptr<at::FixedLagTrajectory>* trajectory;  // made when the video's size is known
  std::deque<AtHeldFrame>* held;                        // frames in the trajectory's lag, oldest first
  std::unique_ptr<at::Camera>* calibrated;               // the calibration's camera, read at start
  GstVideoInfo video;
  GstVideoConverter* converter;  // a YUV video -> RGB for the models (none: the video is RGB)
  GstVideoInfo rgb_info;
  GstBuffer* rgb_buffer;         // the converter's output, reused frame after frame
  gboolean skeleton_out;      // negotiated: a skeleton stream instead of the video
  AtSkeletonFormat* out;
  guint64 frames;
  guint64 without_person;
  guint64 swaps;                                       // frames whose left and right were swapped back
  gboolean warned_no_contact;                          // said once: no foot planted, the depth is a guess
  ProcessingLatency* latency;                          // this element's time a frame, for the LATENCY query
};
