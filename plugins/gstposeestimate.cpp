/**
 * SECTION:element-poseestimate
 *
 * Finds a person in video with BlazePose (through OpenCV's DNN module): 33 landmarks in frame
 * pixels with their visibility, metric 3D world landmarks and, on request, the person mask. It
 * detects once and then follows the person from frame to frame, detecting again when it is lost,
 * and smooths the landmarks (One-Euro). What comes out is chosen by caps negotiation on its one
 * source pad: the same video with an AtPoseMeta on every frame (for skeletonoverlay and
 * applications), or an application/x-skeleton stream, in world or image space, in any layout.
 * A frame without a person gives a skeleton of zero confidences with the GAP flag.
 *
 * World skeletons are where the camera saw the person (trajectory=true, the default): the
 * metric landmarks placed so that they project onto the image landmarks through the camera
 * (calibration= and camera=, else a pinhole of diagonal field of view fov=), the depth filtered
 * over time, in a world of +Y up with the floor at y = 0: the calibration's world, or one whose
 * floor is fitted to the feet where they rest (settling over the first second or so; the origin
 * is on the floor under the camera, which looks towards -Z). Each placed frame carries an
 * AtImageJointsMeta (imagejointsmeta.h): its joints in the video's pixels and the camera in that
 * world, for smplposegen's image-joint term, and an AtFootContactsMeta (footcontactsmeta.h): the
 * feet it saw planted, which skelretarget holds. trajectory=false gives hips-centred skeletons.
 * World frames come out trajectory-lag (100 ms) later, smoothed with the frames after them as
 * well as before (at::FixedLagTrajectory): the same frames, in order, with their own timestamps;
 * the lag is in the LATENCY answer, and the end of the stream, a new segment, a discont or another
 * person gives what is held. trajectory-lag=0 is causal (live use).
 * A skeleton stream carries the chosen person only, so the others are then followed 15 times a
 * second rather than every frame (the video output's AtPoseMeta has everybody in every frame).
 * It reads the decoder's I420 or NV12 as well as RGB, converting with GStreamer's own converter.
 *
 * ## Example launch lines
 * |[
 * gst-launch-1.0 filesrc location=demo.mp4 ! decodebin ! videoconvert ! poseestimate ! skelretarget target-model=default ! smplposegen ! smplrender ! videoconvert ! autovideosink
 * gst-launch-1.0 filesrc location=demo.mp4 ! decodebin ! videoconvert ! poseestimate ! application/x-skeleton,layout=coco-17,space=image ! filesink location=k.raw
 * gst-launch-1.0 filesrc location=demo.mp4 ! decodebin ! videoconvert ! poseestimate mask=blazepose ! skeletonoverlay ! videoconvert ! autovideosink
 * gst-launch-1.0 filesrc location=cam01.mp4 ! decodebin ! videoconvert ! poseestimate calibration=Calib.toml camera=cam01 ! motionenc ! filesink location=cam01.json
 * ]|
 */
#include "gstposeestimate.h"

#include <optional>

#include <opencv2/imgproc.hpp>

#include "perception/pose_skeleton.h"
#include "target/calibration.h"
#include "footcontactsmeta.h"
#include "imagejointsmeta.h"
#include "posemeta.h"
#include "rate_preference.h"
#include "videoframe.h"

GST_DEBUG_CATEGORY_STATIC(poseestimate_debug);
#define GST_CAT_DEFAULT poseestimate_debug

enum { PROP_0, PROP_MODEL, PROP_MODEL_DIR, PROP_MIN_CONFIDENCE, PROP_SMOOTHING, PROP_MASK, PROP_LAYOUT, PROP_SPACE, PROP_TRACKING,
       PROP_TRAJECTORY, PROP_CALIBRATION, PROP_CAMERA, PROP_CALIBRATION_UP, PROP_FOV, PROP_PERSON, PROP_MAX_PEOPLE,
       PROP_SPLIT_DETECTION, PROP_TRAJECTORY_LAG };
#define DEFAULT_MIN_CONFIDENCE 0.5
// I420 and NV12 as decoders give them: converted here into one buffer kept from frame to frame
// (through a videoconvert before, each frame's RGB was new memory: page faults, kernel time).
#define VIDEO_FORMATS "{ RGB, BGR, RGBA, BGRA, RGBx, BGRx, I420, NV12 }"

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE(VIDEO_FORMATS)));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE(VIDEO_FORMATS) "; " AT_SKELETON_CAPS));

G_DEFINE_TYPE(GstPoseEstimate, at_pose_estimate, GST_TYPE_ELEMENT);

static GType at_pose_model_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::BlazePoseVariant::Lite), "BlazePose lite (fastest)", "lite"},
      {static_cast<gint>(at::BlazePoseVariant::Full), "BlazePose full", "full"},
      {static_cast<gint>(at::BlazePoseVariant::Heavy), "BlazePose heavy (most accurate)", "heavy"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtPoseModel", values));
  return type;
}

static GType at_skeleton_space_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {{static_cast<gint>(at::SkeletonSpace::World), "World (metres, +Y up)", "world"},
                                      {static_cast<gint>(at::SkeletonSpace::Image), "Image (frame pixels)", "image"},
                                      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtSkeletonSpace", values));
  return type;
}

static GType at_calibration_up_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {{1, "Z up (a lab such as Pose2Sim's: floor at Z = 0)", "z"},
                                      {0, "Y up", "y"},
                                      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtCalibrationUp", values));
  return type;
}

// The names "false" and "true" keep the boolean this property was readable: mask=true is BlazePose's.
static GType at_pose_mask_get_type() {
  static GType type = 0;
  static const GEnumValue values[] = {{AT_POSE_MASK_NONE, "false", "none"},
                                      {AT_POSE_MASK_BLAZEPOSE, "true", "blazepose"},
                                      {AT_POSE_MASK_MATTE, "matte", "matte"},
                                      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtPoseMask", values));
  return type;
}

static gint blazepose_layout_value() {
  const auto& all = at::allJointLayouts();
  for (size_t i = 0; i < all.size(); ++i)
    if (all[i]->name == "blazepose-33") return static_cast<gint>(i);
  return 0;
}

std::string at_default_pose_model_dir() {
  const char* env = g_getenv("ACTIONTRANSFER_POSE_MODELS");
  return env ? env : AT_DEFAULT_POSE_MODELS;
}

static void reset_temporal_state(GstPoseEstimate* self, const char* why) {
  GST_DEBUG_OBJECT(self, "reset (%s)", why);
  if (*self->tracker) (*self->tracker)->reset();
  if (*self->people) (*self->people)->reset();
  if (*self->matter) (*self->matter)->reset();
  self->chosen = 0;
  self->left_right->reset();
  self->legs->reset();
  if (*self->trajectory) (*self->trajectory)->reset();
  self->held->clear();
}

/* The frames the trajectory gave, as skeleton buffers, each with the timestamps of the frame it is. */
static GstFlowReturn push_trajectory_frames(GstPoseEstimate* self, const std::vector<at::FixedLagTrajectory::Frame>& frames) {
  GstFlowReturn ret = GST_FLOW_OK;
  for (const auto& f : frames) {
    if (self->held->empty()) break;  // cannot be: one out for each in
    const AtHeldFrame h = std::move(self->held->front());
    self->held->pop_front();
    if (ret != GST_FLOW_OK) continue;  // downstream said stop: the rest are dropped
    static const at::JointLayout& landmarks = at::jointLayout("blazepose-33");
    at::Skeleton skeleton(landmarks);  // a gap: no joints
    std::optional<at::Skeleton> image;
    if (f.joints) {
      skeleton = at::skeletonFromPose(h.pose, *f.joints, self->settings->min_confidence);
      image = at::convertLayout(at::skeletonFromPose(h.pose, at::SkeletonSpace::Image, self->settings->min_confidence),
                                *self->out->layout);
    } else if (h.pose.found) {
      GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": too few visible joints to place the person", h.frame);
    }
    GstBuffer* out = at_skeleton_buffer_new(at::convertLayout(skeleton, *self->out->layout));
    GST_BUFFER_PTS(out) = h.pts, GST_BUFFER_DTS(out) = h.dts, GST_BUFFER_DURATION(out) = h.duration;
    GST_BUFFER_OFFSET(out) = h.offset, GST_BUFFER_OFFSET_END(out) = h.offset_end;
    // As gst_buffer_copy_into copies flags: all but TAG_MEMORY, which is about the buffer's own memory.
    GST_BUFFER_FLAGS(out) = (h.flags & ~GST_BUFFER_FLAG_TAG_MEMORY) | (GST_BUFFER_FLAGS(out) & GST_BUFFER_FLAG_TAG_MEMORY);
    if (!f.joints) GST_BUFFER_FLAG_SET(out, GST_BUFFER_FLAG_GAP);
    else {
      at_buffer_add_image_joints_meta(out, f.camera, *image);
      at_buffer_add_foot_contacts_meta(out, f.contacts);
    }
    ret = gst_pad_push(self->srcpad, out);
  }
  return ret;
}

/* Everything in the trajectory's lag given out (the end of the stream, another person, a new segment). */
static GstFlowReturn drain_trajectory(GstPoseEstimate* self) {
  if (!*self->trajectory || self->held->empty()) return GST_FLOW_OK;
  return push_trajectory_frames(self, (*self->trajectory)->flush());
}

static gboolean start(GstPoseEstimate* self) {
  const AtPoseEstimateSettings& s = *self->settings;
  const std::string dir = s.model_dir.empty() ? at_default_pose_model_dir() : s.model_dir;
  at::PoseTrackerOptions o;
  o.minDetectionScore = s.min_confidence;
  o.smoothing = s.smoothing;
  o.mask = s.mask != AT_POSE_MASK_NONE;  // the matte keeps the part of it BlazePose's mask covers
  try {
    if (s.tracking) {
      at::PeopleTrackerOptions po;
      po.pose = o;
      po.choice = at::PersonChoice::parse(s.person);
      po.maxPeople = s.max_people;
      po.splitDetection = s.split_detection;
      self->people->reset(new at::PeopleTracker(at::BlazePoseFiles::in(dir, s.variant),
                                                at::BlazePoseFiles::in(dir, at::BlazePoseVariant::Lite).landmarks, po));
    } else {
      self->tracker->reset(new at::PoseTracker(at::BlazePoseFiles::in(dir, s.variant), o));
    }
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, NOT_FOUND, ("%s", e.what()), ("model-dir %s", dir.c_str()));
    return FALSE;
  }
  GST_INFO_OBJECT(self, "BlazePose %s from %s", at::blazePoseVariantName(s.variant), dir.c_str());
  self->matter->reset();
  if (s.mask == AT_POSE_MASK_MATTE) {
    try {
      self->matter->reset(new at::PersonMatter(at::PersonMatter::fileIn(dir)));
    } catch (const std::exception& e) {
      GST_ELEMENT_WARNING(self, RESOURCE, NOT_FOUND, ("%s; the mask is BlazePose's", e.what()), ("model-dir %s", dir.c_str()));
    }
  }
  self->calibrated->reset();
  if (s.camera.empty() != s.calibration.empty()) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("%s", s.camera.empty() ? "calibration needs camera: the calibration's camera that filmed the video"
                                                                        : "camera needs calibration: the file the camera is in"),
                      (nullptr));
    return FALSE;
  }
  if (!s.calibration.empty()) {
    try {
      std::vector<at::CalibratedCamera> cameras = at::readCalibration(s.calibration);
      if (s.calibration_z_up) at::calibrationToYUp(cameras);
      self->calibrated->reset(new at::Camera(at::calibratedCamera(cameras, s.camera, s.calibration).camera));
    } catch (const std::exception& e) {
      GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("%s", e.what()), ("calibration %s", s.calibration.c_str()));
      return FALSE;
    }
  }
  self->frames = self->without_person = self->swaps = 0;
  self->warned_no_contact = FALSE;
  return TRUE;
}

/* The video's camera at the video's size: the calibration's (scaled), else one of the field of view. */
static void make_trajectory(GstPoseEstimate* self) {
  const int w = GST_VIDEO_INFO_WIDTH(&self->video), h = GST_VIDEO_INFO_HEIGHT(&self->video);
  at::Camera camera;
  if (*self->calibrated) {
    const at::Camera& c = **self->calibrated;
    if (std::abs(static_cast<double>(c.width) / c.height - static_cast<double>(w) / h) > 0.01)
      GST_ELEMENT_WARNING(self, STREAM, FORMAT,
                          ("the video is %dx%d but camera %s of %s is %dx%d: its intrinsics are scaled, which a crop "
                           "or a turned video makes wrong", w, h, self->settings->camera.c_str(),
                           self->settings->calibration.c_str(), c.width, c.height), (nullptr));
    camera = at::resizedCamera(c, w, h);
  } else {
    camera.width = w, camera.height = h;
    camera.K = at::intrinsicsFromDiagonalFov(w, h, self->settings->fov);
  }
  self->trajectory->reset(new at::FixedLagTrajectory(camera, static_cast<bool>(*self->calibrated),
                                                     self->settings->trajectory_lag_ms / 1000.0));
  self->held->clear();
}

/* Video out when downstream takes our input's caps, a skeleton stream when it takes those. */
static gboolean negotiate(GstPoseEstimate* self, GstCaps* incaps) {
  GstCaps* peer = gst_pad_peer_query_caps(self->srcpad, nullptr);
  GstCaps* skeleton_templ = gst_caps_from_string(AT_SKELETON_CAPS);
  const bool video_ok = gst_caps_can_intersect(peer, incaps);
  GstCaps* skeleton = gst_caps_intersect(peer, skeleton_templ);
  gst_caps_unref(skeleton_templ);
  gst_caps_unref(peer);
  GstCaps* out = nullptr;
  if (video_ok) {
    self->skeleton_out = FALSE;
    out = gst_caps_ref(incaps);
  } else if (!gst_caps_is_empty(skeleton)) {
    self->skeleton_out = TRUE;
    // One skeleton per frame: of the rates downstream takes, the video's own (a renderer further
    // on may prefer another, for a source that resamples; rate_preference.h).
    GstCaps* ours = at_caps_taking_rate_first(skeleton, self->video.fps_n, self->video.fps_d);
    gst_caps_unref(skeleton);
    skeleton = gst_caps_make_writable(gst_caps_truncate(ours));
    GstStructure* st = gst_caps_get_structure(skeleton, 0);
    const at::JointLayout& wanted = at_joint_layout_from_enum(self->settings->layout);
    gst_structure_fixate_field_string(st, "layout", wanted.name.c_str());
    gst_structure_fixate_field_string(st, "space", self->settings->space == at::SkeletonSpace::World ? "world" : "image");
    gst_structure_fixate_field_nearest_fraction(st, "framerate", self->video.fps_n, self->video.fps_d);
    const at::JointLayout& chosen = at::jointLayout(gst_structure_get_string(st, "layout"));
    gst_structure_set(st, "joints", G_TYPE_INT, chosen.size(), nullptr);
    out = gst_caps_fixate(gst_caps_ref(skeleton));
    if (!at_skeleton_format_from_caps(out, *self->out)) {
      gst_caps_unref(out);
      out = nullptr;
    }
  }
  gst_caps_unref(skeleton);
  if (!out) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("downstream takes neither this video nor a skeleton stream"), (nullptr));
    return FALSE;
  }
  // The others are looked at 15 times a second, at half the cost at 30 frames/s. A skeleton
  // stream carries the chosen person only: they keep their landmarks between, enough to keep
  // them apart from him. The video output draws them: they move with the image between.
  if (*self->people)
    (*self->people)->followOthersAt(15.0, self->skeleton_out ? at::OthersBetweenRuns::Held : at::OthersBetweenRuns::Carried);
  GST_INFO_OBJECT(self, "output %" GST_PTR_FORMAT, out);
  const gboolean ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(out));
  gst_caps_unref(out);
  return ok;
}

/* The frame's work is done: its time goes into the latency this element reports. */
static void record_latency(GstPoseEstimate* self, gint64 started) {
  if (self->latency->record(static_cast<GstClockTime>(g_get_monotonic_time() - started) * GST_USECOND)) {
    GST_DEBUG_OBJECT(self, "latency now %" GST_TIME_FORMAT, GST_TIME_ARGS(self->latency->reported()));
    gst_element_post_message(GST_ELEMENT(self), gst_message_new_latency(GST_OBJECT(self)));
  }
}

/* A YUV video to RGB with GStreamer's own converter (videoconvert's: the video's colorimetry
 * honoured, the same pixels), into one buffer reused frame after frame. */
static void free_rgb_converter(GstPoseEstimate* self) {
  if (self->converter) gst_video_converter_free(self->converter);
  self->converter = nullptr;
  gst_clear_buffer(&self->rgb_buffer);
}

static gboolean make_rgb_converter(GstPoseEstimate* self, const GstVideoInfo& in) {
  free_rgb_converter(self);
  if (!GST_VIDEO_INFO_IS_YUV(&in)) return TRUE;  // the RGB formats are read as they are
  GstVideoInfo& out = self->rgb_info;
  gst_video_info_set_format(&out, GST_VIDEO_FORMAT_RGB, GST_VIDEO_INFO_WIDTH(&in), GST_VIDEO_INFO_HEIGHT(&in));
  out.fps_n = in.fps_n, out.fps_d = in.fps_d, out.par_n = in.par_n, out.par_d = in.par_d;  // as the converter wants
  out.interlace_mode = in.interlace_mode;
  self->converter = gst_video_converter_new(const_cast<GstVideoInfo*>(&in), &out, nullptr);
  if (!self->converter) return FALSE;
  self->rgb_buffer = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&out), nullptr);
  return self->rgb_buffer != nullptr;
}

/* Runs `work` on the frame in RGB. */
template <typename Work>
static void with_rgb(GstPoseEstimate* self, const GstVideoFrame& frame, Work&& work) {
  if (!self->converter) {
    work(at_video_frame_rgb(frame));
    return;
  }
  GstVideoFrame rgb;
  if (!gst_video_frame_map(&rgb, &self->rgb_info, self->rgb_buffer, GST_MAP_READWRITE))
    throw std::runtime_error("cannot map the RGB frame");
  gst_video_converter_frame(self->converter, &frame, &rgb);
  try {
    work(at_video_frame_rgb(rgb));
  } catch (...) {
    gst_video_frame_unmap(&rgb);
    throw;
  }
  gst_video_frame_unmap(&rgb);
}

static GstFlowReturn at_pose_estimate_chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  auto* self = AT_POSE_ESTIMATE(parent);
  if ((!*self->tracker && !*self->people) || GST_VIDEO_INFO_FORMAT(&self->video) == GST_VIDEO_FORMAT_UNKNOWN) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("no video caps before the first buffer"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  if (GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_DISCONT) && self->frames > 0) {
    const GstFlowReturn drained = drain_trajectory(self);  // the frames before the break are whole
    reset_temporal_state(self, "discont");
    if (drained != GST_FLOW_OK) {
      gst_buffer_unref(buf);
      return drained;
    }
  }
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &self->video, buf, GST_MAP_READ)) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("frame %" G_GUINT64_FORMAT ": cannot map the video frame", self->frames), (nullptr));
    return GST_FLOW_ERROR;
  }
  const gint64 started = g_get_monotonic_time();
  const GstClockTime pts = GST_BUFFER_PTS(buf);
  const double seconds = GST_CLOCK_TIME_IS_VALID(pts) ? static_cast<double>(pts) / GST_SECOND
                         : self->video.fps_n > 0 ? static_cast<double>(self->frames) * self->video.fps_d / self->video.fps_n
                                                 : self->frames / 30.0;
  at::PoseLandmarks pose;
  at::PeopleFrame people;
  try {
    with_rgb(self, frame, [&](const cv::Mat& rgb) {
      if (*self->people) {
        people = (*self->people)->process(rgb, seconds);
        if (people.chosen >= 0) pose = people.people[people.chosen];
      } else {
        (*self->tracker)->reset();
        pose = (*self->tracker)->process(rgb, seconds);
      }
      if (pose.found && *self->matter) {
        // Its states follow one person through a video; a photo (tracking=false) settles them on itself.
        if (pose.person != self->chosen) (*self->matter)->reset();
        pose.mask = *self->people ? (*self->matter)->matte(rgb, pose.region, pose.mask)
                                  : (*self->matter)->matteStill(rgb, pose.region, pose.mask);
        if (people.chosen >= 0) people.people[people.chosen].mask = pose.mask;
      }
    });
  } catch (const std::exception& e) {
    gst_video_frame_unmap(&frame);
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, LIBRARY, FAILED, ("frame %" G_GUINT64_FORMAT ": %s", self->frames, e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }
  gst_video_frame_unmap(&frame);
  if (pose.found && pose.person != self->chosen) {
    // Another person than the last frame's (the choice still open, or the chosen found again):
    // the trajectory's depth starts afresh.
    if (self->chosen != 0 && *self->trajectory) {
      const GstFlowReturn drained = drain_trajectory(self);  // the last person's frames, smoothed with what there is
      (*self->trajectory)->reset();
      if (drained != GST_FLOW_OK) {
        gst_buffer_unref(buf);
        return drained;
      }
    }
    self->left_right->reset();
    self->legs->reset();
    GST_DEBUG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": following person %d", self->frames, pose.person);
    self->chosen = pose.person;
  }
  if (*self->people && self->left_right->correct(pose, seconds)) {
    // A slip of the model's, not a turn: the chosen person's left and right put back.
    GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": left and right swapped back", self->frames);
    people.people[people.chosen] = pose;
    self->swaps++;
  }
  if (*self->people && self->legs->correct(pose, seconds)) {
    // The feet alone swapped where the legs pass each other.
    GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": the feet swapped back", self->frames);
    people.people[people.chosen] = pose;
    self->swaps++;
  }
  if (!pose.found) {
    self->without_person++;
    GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": no person", self->frames);
  }
  self->frames++;
  if (!self->skeleton_out) {
    buf = gst_buffer_make_writable(buf);
    at_buffer_add_pose_meta(buf, pose, people.people);
    record_latency(self, started);
    return gst_pad_push(self->srcpad, buf);
  }
  if (self->out->space == at::SkeletonSpace::World && self->settings->trajectory && *self->trajectory) {
    // In the world: where the camera saw the person, on the floor, `trajectory-lag` later. A person
    // too hidden to place is a gap, never a hips-centred frame among placed ones.
    AtHeldFrame held{GST_BUFFER_PTS(buf), GST_BUFFER_DTS(buf), GST_BUFFER_DURATION(buf), GST_BUFFER_OFFSET(buf),
                     GST_BUFFER_OFFSET_END(buf), GST_BUFFER_FLAGS(buf), pose, self->frames - 1};
    held.pose.mask = cv::Mat();
    gst_buffer_unref(buf);
    self->held->push_back(std::move(held));
    const auto ready = (*self->trajectory)->process(pose, seconds);
    if (!self->warned_no_contact && (*self->trajectory)->trajectory().secondsWithoutContact() >= 2.0) {
      // A close-up, a cropped frame, a person in the air: nothing to anchor the depth to.
      GST_ELEMENT_WARNING(self, STREAM, DECODE,
                          ("frame %" G_GUINT64_FORMAT ": no foot seen planted on the floor in 2 s: the person's depth is a "
                           "guess from the body's size", self->frames - 1), (nullptr));
      self->warned_no_contact = TRUE;
    }
    record_latency(self, started);
    return push_trajectory_frames(self, ready);
  }
  const at::Skeleton s = at::convertLayout(at::skeletonFromPose(pose, self->out->space, self->settings->min_confidence),
                                           *self->out->layout);
  GstBuffer* out = at_skeleton_buffer_new(s);
  gst_buffer_copy_into(out, buf, static_cast<GstBufferCopyFlags>(GST_BUFFER_COPY_TIMESTAMPS | GST_BUFFER_COPY_FLAGS), 0, -1);
  if (!pose.found) GST_BUFFER_FLAG_SET(out, GST_BUFFER_FLAG_GAP);
  gst_buffer_unref(buf);
  record_latency(self, started);
  return gst_pad_push(self->srcpad, out);
}

static gboolean at_pose_estimate_src_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  auto* self = AT_POSE_ESTIMATE(parent);
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY) {
    // World frames wait for the trajectory's lag on top of the work.
    const bool lagged = self->skeleton_out && self->out->space == at::SkeletonSpace::World && self->settings->trajectory;
    return self->latency->answer(pad, parent, query, lagged ? self->settings->trajectory_lag_ms * GST_MSECOND : 0);
  }
  return gst_pad_query_default(pad, parent, query);
}

static gboolean at_pose_estimate_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = AT_POSE_ESTIMATE(parent);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps;
      gst_event_parse_caps(event, &caps);
      GstVideoInfo info;
      if (!gst_video_info_from_caps(&info, caps)) {
        gst_event_unref(event);
        return FALSE;
      }
      if (!make_rgb_converter(self, info)) {
        GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("cannot convert %" GST_PTR_FORMAT " to RGB", caps), (nullptr));
        gst_event_unref(event);
        return FALSE;
      }
      self->video = info;
      make_trajectory(self);
      const gboolean ok = negotiate(self, caps);
      gst_event_unref(event);
      return ok;
    }
    case GST_EVENT_FLUSH_STOP:
      reset_temporal_state(self, "flush-stop");
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_SEGMENT:
      drain_trajectory(self);  // the last segment's frames before the new one
      reset_temporal_state(self, "segment");
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS: {
      drain_trajectory(self);
      GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " frames, %" G_GUINT64_FORMAT " without a person, %" G_GUINT64_FORMAT
                      " with left and right swapped back, %d detections", self->frames, self->without_person, self->swaps,
                      *self->tracker ? (*self->tracker)->detections() : *self->people ? (*self->people)->detections() : 0);
      at::PeopleTracker* tracker = self->people->get();
      if (tracker) {  // where the models' time went: the per-stage profile, without a benchmark build
        const at::PeopleTrackerCosts& c = tracker->costs();
        GST_INFO_OBJECT(self, "model time: detector %.2f s (%d runs, %d candidates looked at), chosen %.2f s (%d runs), "
                        "others %.2f s (%d runs, %d carried)", c.detector, c.detectorRuns, c.candidateRuns, c.chosen,
                        c.chosenRuns, c.others, c.otherRuns, c.carried);
      }
      // A person asked for by number or place who never showed is an error, not an empty result.
      if (tracker && self->settings->person != "largest" && self->frames > 0 &&
          (tracker->chosenId() == 0 || !tracker->seen().count(tracker->chosenId()))) {
        std::string found;
        for (const auto& [id, seen] : tracker->seen()) found += (found.empty() ? "" : ", ") + std::to_string(id);
        GST_ELEMENT_ERROR(self, STREAM, FAILED,
                          ("person=%s: nobody of that %s in the video (people found: %s)", self->settings->person.c_str(),
                           self->settings->person.find(',') != std::string::npos ? "place" : "number",
                           found.empty() ? "none" : found.c_str()),
                          (nullptr));
        gst_event_unref(event);
        return FALSE;
      }
      return gst_pad_event_default(pad, parent, event);
    }
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

/* Upstream may send any of our formats when downstream takes skeletons; otherwise only what
 * downstream takes (the video passes through). Allocation is downstream's only for video. */
static gboolean at_pose_estimate_sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  auto* self = AT_POSE_ESTIMATE(parent);
  if (GST_QUERY_TYPE(query) == GST_QUERY_ALLOCATION && self->skeleton_out) return FALSE;
  if (GST_QUERY_TYPE(query) == GST_QUERY_CAPS) {
    GstCaps* filter;
    gst_query_parse_caps(query, &filter);
    GstCaps* templ = gst_pad_get_pad_template_caps(pad);
    GstCaps* peer = gst_pad_peer_query_caps(self->srcpad, nullptr);
    GstCaps* skeleton = gst_caps_from_string(AT_SKELETON_CAPS);
    GstCaps* allowed = gst_caps_can_intersect(peer, skeleton) ? gst_caps_ref(templ) : gst_caps_intersect(peer, templ);
    gst_caps_unref(skeleton);
    gst_caps_unref(peer);
    gst_caps_unref(templ);
    GstCaps* result = filter ? gst_caps_intersect_full(filter, allowed, GST_CAPS_INTERSECT_FIRST) : gst_caps_ref(allowed);
    gst_caps_unref(allowed);
    gst_query_set_caps_result(query, result);
    gst_caps_unref(result);
    return TRUE;
  }
  return gst_pad_query_default(pad, parent, query);
}

static GstStateChangeReturn at_pose_estimate_change_state(GstElement* element, GstStateChange transition) {
  auto* self = AT_POSE_ESTIMATE(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED && !start(self)) return GST_STATE_CHANGE_FAILURE;
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(at_pose_estimate_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) {
    reset_temporal_state(self, "ready");
    self->tracker->reset();
    self->people->reset();
    self->trajectory->reset();
    self->latency->reset();
    free_rgb_converter(self);
    gst_video_info_init(&self->video);
  }
  return ret;
}

static void at_pose_estimate_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_POSE_ESTIMATE(object);
  AtPoseEstimateSettings& s = *self->settings;
  switch (id) {
    case PROP_MODEL: s.variant = static_cast<at::BlazePoseVariant>(g_value_get_enum(value)); break;
    case PROP_MODEL_DIR: s.model_dir = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_MIN_CONFIDENCE: s.min_confidence = g_value_get_double(value); break;
    case PROP_SMOOTHING: s.smoothing = g_value_get_boolean(value); break;
    case PROP_TRACKING: s.tracking = g_value_get_boolean(value); break;
    case PROP_MASK: s.mask = g_value_get_enum(value); break;
    case PROP_LAYOUT: s.layout = g_value_get_enum(value); break;
    case PROP_SPACE: s.space = static_cast<at::SkeletonSpace>(g_value_get_enum(value)); break;
    case PROP_TRAJECTORY: s.trajectory = g_value_get_boolean(value); break;
    case PROP_CALIBRATION: s.calibration = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_CAMERA: s.camera = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_CALIBRATION_UP: s.calibration_z_up = g_value_get_enum(value) == 1; break;
    case PROP_FOV: s.fov = g_value_get_double(value); break;
    case PROP_TRAJECTORY_LAG: s.trajectory_lag_ms = g_value_get_uint(value); break;
    case PROP_PERSON: {
      const char* text = g_value_get_string(value);
      try {
        at::PersonChoice::parse(text ? text : "");
        s.person = text && *text ? text : "largest";
      } catch (const std::invalid_argument& e) {
        g_warning("poseestimate: %s (kept %s)", e.what(), s.person.c_str());
      }
      break;
    }
    case PROP_MAX_PEOPLE: s.max_people = g_value_get_int(value); break;
    case PROP_SPLIT_DETECTION: s.split_detection = g_value_get_boolean(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_pose_estimate_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_POSE_ESTIMATE(object);
  const AtPoseEstimateSettings& s = *self->settings;
  switch (id) {
    case PROP_MODEL: g_value_set_enum(value, static_cast<gint>(s.variant)); break;
    case PROP_MODEL_DIR: g_value_set_string(value, s.model_dir.c_str()); break;
    case PROP_MIN_CONFIDENCE: g_value_set_double(value, s.min_confidence); break;
    case PROP_SMOOTHING: g_value_set_boolean(value, s.smoothing); break;
    case PROP_TRACKING: g_value_set_boolean(value, s.tracking); break;
    case PROP_MASK: g_value_set_enum(value, s.mask); break;
    case PROP_LAYOUT: g_value_set_enum(value, s.layout); break;
    case PROP_SPACE: g_value_set_enum(value, static_cast<gint>(s.space)); break;
    case PROP_TRAJECTORY: g_value_set_boolean(value, s.trajectory); break;
    case PROP_CALIBRATION: g_value_set_string(value, s.calibration.c_str()); break;
    case PROP_CAMERA: g_value_set_string(value, s.camera.c_str()); break;
    case PROP_CALIBRATION_UP: g_value_set_enum(value, s.calibration_z_up ? 1 : 0); break;
    case PROP_FOV: g_value_set_double(value, s.fov); break;
    case PROP_TRAJECTORY_LAG: g_value_set_uint(value, s.trajectory_lag_ms); break;
    case PROP_PERSON: g_value_set_string(value, s.person.c_str()); break;
    case PROP_MAX_PEOPLE: g_value_set_int(value, s.max_people); break;
    case PROP_SPLIT_DETECTION: g_value_set_boolean(value, s.split_detection); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_pose_estimate_finalize(GObject* object) {
  auto* self = AT_POSE_ESTIMATE(object);
  delete self->tracker;
  delete self->people;
  delete self->matter;
  delete self->trajectory;
  delete self->held;
  delete self->left_right;
  delete self->legs;
  delete self->calibrated;
  free_rgb_converter(self);
  delete self->settings;
  delete self->out;
  delete self->latency;
  G_OBJECT_CLASS(at_pose_estimate_parent_class)->finalize(object);
}

static void at_pose_estimate_class_init(GstPoseEstimateClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_pose_estimate_set_property;
  gobject_class->get_property = at_pose_estimate_get_property;
  gobject_class->finalize = at_pose_estimate_finalize;
  element_class->change_state = at_pose_estimate_change_state;
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(gobject_class, PROP_MODEL,
      g_param_spec_enum("model", "Model", "BlazePose landmark model", at_pose_model_get_type(),
                        static_cast<gint>(at::BlazePoseVariant::Full), flags));
  g_object_class_install_property(gobject_class, PROP_MODEL_DIR,
      g_param_spec_string("model-dir", "Model folder",
                          "Folder of the converted models (blazepose-*.pb); empty: ACTIONTRANSFER_POSE_MODELS or the build's",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_MIN_CONFIDENCE,
      g_param_spec_double("min-confidence", "Minimum confidence",
                          "Detection score to accept a person, and visibility below which an image-space joint gets "
                          "confidence 0 (world joints keep their place)", 0.0,
                          1.0, DEFAULT_MIN_CONFIDENCE, flags));
  g_object_class_install_property(gobject_class, PROP_SMOOTHING,
      g_param_spec_boolean("smoothing", "Smoothing", "One-Euro filtering of the landmarks over time", TRUE, flags));
  g_object_class_install_property(gobject_class, PROP_TRACKING,
      g_param_spec_boolean("tracking", "Tracking",
                           "Follow the person from frame to frame; off: every frame on its own (photos, e.g. before "
                           "uvtexturefuse)", TRUE, flags));
  g_object_class_install_property(gobject_class, PROP_MASK,
      g_param_spec_enum("mask", "Mask",
                        "Put the person mask (frame size) into the meta: none (or false); blazepose (or true), "
                        "BlazePose's soft mask; matte, Robust Video Matting's alpha matte of the chosen person "
                        "(rvm.pb in model-dir; sharp at the hair and fingers, about 200 ms a frame on two cores)",
                        at_pose_mask_get_type(), AT_POSE_MASK_NONE, flags));
  g_object_class_install_property(gobject_class, PROP_LAYOUT,
      g_param_spec_enum("layout", "Layout", "Joint layout of a skeleton output (when caps leave it open)",
                        AT_TYPE_JOINT_LAYOUT, blazepose_layout_value(), flags));
  g_object_class_install_property(gobject_class, PROP_SPACE,
      g_param_spec_enum("space", "Space", "Space of a skeleton output (when caps leave it open)", at_skeleton_space_get_type(),
                        static_cast<gint>(at::SkeletonSpace::World), flags));
  g_object_class_install_property(gobject_class, PROP_TRAJECTORY,
      g_param_spec_boolean("trajectory", "Trajectory",
                           "World skeletons where the camera saw the person, on the floor (+Y up, floor y = 0): the "
                           "calibration's world, or a floor fitted to the feet; off: hips-centred", TRUE, flags));
  g_object_class_install_property(gobject_class, PROP_CALIBRATION,
      g_param_spec_string("calibration", "Calibration",
                          "Calibration file (OpenCV/Pose2Sim TOML) of the camera that filmed the video (with camera=)",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_CAMERA,
      g_param_spec_string("camera", "Camera", "Name of the calibration's camera that filmed the video", "", flags));
  g_object_class_install_property(gobject_class, PROP_CALIBRATION_UP,
      g_param_spec_enum("calibration-up", "Calibration up", "The calibration world's up axis", at_calibration_up_get_type(),
                        1, flags));
  g_object_class_install_property(gobject_class, PROP_FOV,
      g_param_spec_double("fov", "Field of view",
                          "Diagonal field of view of an uncalibrated camera, degrees (default: a phone's main camera, "
                          "26 mm equivalent)", 10.0, 170.0, at::kDefaultDiagonalFovDegrees, flags));
  g_object_class_install_property(gobject_class, PROP_TRAJECTORY_LAG,
      g_param_spec_uint("trajectory-lag", "Trajectory lag",
                        "Milliseconds a world frame is held so that the body's path is smoothed with the frames after it "
                        "as well as before (the depth's noise and the pops where a foot lands averaged out; reported in "
                        "the LATENCY query); 0: each frame at once, from the frames before it only",
                        0, 1000, 100, flags));
  g_object_class_install_property(gobject_class, PROP_PERSON,
      g_param_spec_string("person", "Person",
                          "Whom the skeleton stream follows among the people tracked: largest (the tallest over the first "
                          "second; again after that person is gone for 3 s while others are seen), an identity number "
                          "(as skeletonoverlay and 'actiontransfer track' show them), or x,y "
                          "(the person at that pixel where first seen); frames without that person are gaps",
                          "largest", flags));
  g_object_class_install_property(gobject_class, PROP_MAX_PEOPLE,
      g_param_spec_int("max-people", "Most people",
                       "How many people are tracked at once; each other than the chosen one costs a lite landmark run "
                       "15 times a second (carried by the image's motion between on the video output). 1 tracks one "
                       "person and looks for others only while nobody is tracked; once the choice is made, anybody "
                       "else found is let go and the search goes on (the fastest: live use)",
                       1, 16, 4, flags));
  g_object_class_install_property(gobject_class, PROP_SPLIT_DETECTION,
      g_param_spec_boolean("split-detection", "Split detection",
                           "A frame that runs the person detector does not also run the landmark model on whom it "
                           "found: they are followed from the next frame (with tracking). A frame then costs one model, "
                           "so the slowest frame is bounded by the slower model, not their sum (live use); a person "
                           "found again is posed a frame later",
                           FALSE, flags));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Pose estimation", "Filter/Analyzer/Video",
                                        "Finds a person's 2D and 3D landmarks and mask in video with BlazePose",
                                        "actiontransfer developers");
  GST_DEBUG_CATEGORY_INIT(poseestimate_debug, "poseestimate", 0, "BlazePose pose estimation");
  gst_type_mark_as_plugin_api(at_pose_model_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(at_skeleton_space_get_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(at_calibration_up_get_type(), static_cast<GstPluginAPIFlags>(0));
}

static void at_pose_estimate_init(GstPoseEstimate* self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, at_pose_estimate_chain);
  gst_pad_set_event_function(self->sinkpad, at_pose_estimate_sink_event);
  gst_pad_set_query_function(self->sinkpad, at_pose_estimate_sink_query);
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_pad_set_query_function(self->srcpad, at_pose_estimate_src_query);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
  self->latency = new ProcessingLatency();
  self->settings = new AtPoseEstimateSettings();
  self->settings->layout = blazepose_layout_value();
  self->tracker = new std::unique_ptr<at::PoseTracker>();
  self->people = new std::unique_ptr<at::PeopleTracker>();
  self->matter = new std::unique_ptr<at::PersonMatter>();
  self->chosen = 0;
  self->trajectory = new std::unique_ptr<at::FixedLagTrajectory>();
  self->held = new std::deque<AtHeldFrame>();
  self->left_right = new at::LeftRightGuard();
  self->legs = new at::LegSwapGuard();
  self->calibrated = new std::unique_ptr<at::Camera>();
  self->converter = nullptr;
  self->rgb_buffer = nullptr;
  self->out = new AtSkeletonFormat();
  gst_video_info_init(&self->video);
  self->skeleton_out = FALSE;
}
