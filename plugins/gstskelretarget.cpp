/**
 * SECTION:element-skelretarget
 *
 * Retargets a skeleton stream onto a target body, as in the paper's "Action Transfer": every
 * frame keeps the source's bone directions and takes the target's bone lengths, rebuilt from the
 * root (the left foot by default). The midpoint of the feet follows the source's trajectory,
 * scaled by the leg-length ratio so strides fit the new body. Planted feet are locked so they do
 * not skate: those the source says (an AtFootContactsMeta, poseestimate's), else those detected
 * on the retargeted ankles (low and slow); the buffer leaves with the feet it held in that meta
 * (smplposegen keeps them there). The camera of an AtImageJointsMeta (poseestimate's image
 * joints) stays where the source's own place is kept (trajectory=keep, start-position empty);
 * otherwise it moves with the body as a whole, so the image joints stay where it projects.
 *
 * Target bone lengths come from a skeleton file (BVH, TRC or JSON: one of its frames), from
 * explicit per-bone lengths, or both (explicit ones win). Without either, the source's own first
 * frame is the target (only the foot lock and smoothing change the motion).
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=131_01.bvh ! motionparse ! skelretarget target-skeleton=tpose.bvh ! motionenc format=bvh ! filesink location=out.bvh
 * ]|
 */
#include "gstskelretarget.h"

#include <cmath>
#include <sstream>

#include "render/body_framing.h"
#include "body/model_file.h"
#include "bodyposestream.h"
#include "footcontactsmeta.h"
#include "imagejointsmeta.h"
#include "target/target_profile.h"
#include "motion/motion_stream.h"
#include "common/text.h"

GST_DEBUG_CATEGORY_STATIC(skelretarget_debug);
#define GST_CAT_DEFAULT skelretarget_debug

enum {
  PROP_0,
  PROP_TARGET_SKELETON,
  PROP_TARGET_FRAME,
  PROP_TARGET_MODEL,
  PROP_TARGET_SHAPE,
  PROP_BONE_LENGTHS,
  PROP_ROOT,
  PROP_START_POSITION,
  PROP_FOOT_LOCK,
  PROP_CONTACT_HEIGHT,
  PROP_CONTACT_SPEED,
  PROP_BLEND_FRAMES,
  PROP_SMOOTHING,
  PROP_TARGET,
  PROP_TRAJECTORY,
  PROP_FIXED_POINT,
};

#define DEFAULT_ROOT at::RetargetRoot::LeftFoot
#define DEFAULT_FOOT_LOCK TRUE
#define DEFAULT_CONTACT_HEIGHT 0.04
#define DEFAULT_CONTACT_SPEED 0.4
#define DEFAULT_BLEND_FRAMES 4
#define DEFAULT_SMOOTHING 0.0
#define DEFAULT_TRAJECTORY at::TrajectoryMode::Fit
#define DEFAULT_FIXED_POINT at::FixedPoint::Feet

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS(AT_SKELETON_MEDIA_TYPE ", layout=(string)" AT_SKELETON_LAYOUTS
                                            ", joints=(int)[1,64], space=(string)world, framerate=(fraction)[0/1,MAX]"));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS(AT_SKELETON_MEDIA_TYPE ", layout=(string)" AT_SKELETON_LAYOUTS
                                            ", joints=(int)[1,64], space=(string)world, framerate=(fraction)[0/1,MAX]"));

GType at_retarget_root_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::RetargetRoot::LeftFoot), "Left foot (the paper's root)", "left-foot"},
      {static_cast<gint>(at::RetargetRoot::Pelvis), "Pelvis (the layout's root joint)", "pelvis"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtRetargetRoot", values));
  return type;
}

GType at_trajectory_mode_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::TrajectoryMode::Fit),
       "Fit: on the target's floor, facing as the target did, kept where its camera sees the whole body", "fit"},
      {static_cast<gint>(at::TrajectoryMode::Keep), "Keep: the motion's own path and heading (calibrated scenes)", "keep"},
      {static_cast<gint>(at::TrajectoryMode::InPlace), "In place: grounded and turned as fit, the pelvis stays put",
       "in-place"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtTrajectoryMode", values));
  return type;
}

GType at_fixed_point_get_type(void) {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(at::FixedPoint::Feet), "The feet's midpoint (the paper's; motion capture)", "feet"},
      {static_cast<gint>(at::FixedPoint::Pelvis), "The pelvis (a video source, whose feet shake more than its pelvis)",
       "pelvis"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("AtFixedPoint", values));
  return type;
}

/* The retargeting options: the properties, and what the target profile says about its floor. */
static at::RetargetOptions retarget_options(const AtSkelRetargetSettings& s) {
  at::RetargetOptions o = s.options;
  o.startPoint = s.start_point;
  if (o.trajectory == at::TrajectoryMode::InPlace) o.footLock = false;  // the feet slide under a body that stays
  if (o.trajectory == at::TrajectoryMode::Fit && s.floor_view) {
    const std::shared_ptr<const at::FloorView> view = s.floor_view;
    o.floorSlack = [view](const Eigen::Vector2d& p, const Eigen::AlignedBox3d& body) { return view->slack(p, body); };
  }
  return o;
}

G_DEFINE_TYPE(GstSkelRetarget, at_skel_retarget, GST_TYPE_BASE_TRANSFORM);

/* The one reset path for temporal state: FLUSH_STOP, SEGMENT, DISCONT, READY. */
static void reset_temporal_state(GstSkelRetarget* self, const char* why) {
  GST_DEBUG_OBJECT(self, "reset (%s)", why);
  if (*self->retargeter) (*self->retargeter)->reset();
}


/* The rest skeleton of a body model (smpl-24 joints of the shaped model), in `layout`. */
static at::Skeleton model_rest_skeleton(const AtSkelRetargetSettings& s, const at::JointLayout& layout) {
  const std::string path = s.target_model == "default" ? at_default_body_model_path() : s.target_model;
  const at::BodyModel m = at::loadAnyBodyModel(path);
  const std::vector<double> shape = at::parseShapeParameters(m, s.target_shape);
  const at::JointPositions rest = at::regressJoints(m, at::shapedVertices(m, shape));
  at::Skeleton smpl(at::jointLayout("smpl-24"));
  for (int j = 0; j < at::kBodyJoints; ++j) {
    smpl.position[j] = rest[j];
    smpl.confidence[j] = 1.0;
  }
  return at::convertLayout(smpl, layout);
}

/* Target bone lengths in `layout` from the settings (and the target's rest skeleton where one is
 * known); throws with a user-facing message. */
static std::optional<at::BoneLengths> load_target(const AtSkelRetargetSettings& s, const at::JointLayout& layout,
                                                  std::optional<at::Skeleton>* rest = nullptr) {
  std::optional<at::BoneLengths> lengths;
  if (rest) rest->reset();
  if (!s.target_model.empty()) {
    const at::Skeleton skel = model_rest_skeleton(s, layout);
    lengths = at::measureBoneLengths(skel);
    if (rest) *rest = skel;
  } else if (!s.target_skeleton.empty()) {
    at::MotionReadOptions o;
    o.layout = &layout;
    const at::Skeleton skel = at::readMotionFrame(s.target_skeleton, s.target_frame, o);
    lengths = at::measureBoneLengths(skel);
    if (rest) *rest = skel;
  }
  if (!s.bone_lengths.empty()) {
    const at::BoneLengths given = at::parseBoneLengths(s.bone_lengths, layout);
    if (!lengths) lengths = given;
    for (int j = 0; j < layout.size(); ++j)
      if (given.known[j]) {
        lengths->length[j] = given.length[j];
        lengths->known[j] = true;
      }
  }
  return lengths;
}

static void validate_settings(GstSkelRetarget* self) {
  AtSkelRetargetSettings& s = *self->settings;
  s.error.clear();
  try {
    if (!s.target_model.empty()) model_rest_skeleton(s, at::jointLayout("smpl-24"));
    if (!s.target_skeleton.empty()) {
      at::MotionReadOptions o;
      at::readMotionFrame(s.target_skeleton, s.target_frame, o);
    }
    if (!s.bone_lengths.empty()) {
      /* The stream's layout is not known yet: the names must fit one of the layouts. */
      std::string first_error;
      bool fits = false;
      for (const at::JointLayout* l : at::allJointLayouts()) {
        try {
          at::parseBoneLengths(s.bone_lengths, *l);
          fits = true;
          break;
        } catch (const std::exception& e) {
          if (first_error.empty()) first_error = e.what();
        }
      }
      if (!fits) throw std::invalid_argument(first_error);
    }
  } catch (const std::exception& e) {
    s.error = e.what();
    GST_WARNING_OBJECT(self, "invalid target: %s", e.what());
  }
}

static gboolean at_skel_retarget_set_caps(GstBaseTransform* trans, GstCaps* incaps, GstCaps*) {
  auto* self = AT_SKEL_RETARGET(trans);
  AtSkeletonFormat f;
  if (!at_skeleton_format_from_caps(incaps, f)) return FALSE;
  try {
    *self->target = load_target(*self->settings, *f.layout, self->target_rest);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("invalid target: %s", e.what()), (nullptr));
    return FALSE;
  }
  *self->format = f;
  self->retargeter->reset();
  if (*self->target) {
    at::RetargetOptions o = retarget_options(*self->settings);
    /* A body model's skeleton is rigid at its branches: keep its angles there so the result is
     * a pose the model can take. */
    o.targetBranches = !self->settings->target_model.empty();
    try {
      self->retargeter->reset(new at::Retargeter(**self->target, o));
      if (*self->target_rest) (*self->retargeter)->setTargetDirections(**self->target_rest);
    } catch (const std::exception& e) {
      GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("cannot retarget layout %s: %s", f.layout->name.c_str(), e.what()), (nullptr));
      return FALSE;
    }
    GST_INFO_OBJECT(self, "target leg length %.3f m in layout %s", (*self->target)->legLength(), f.layout->name.c_str());
  }
  return TRUE;
}

static GstFlowReturn at_skel_retarget_transform_ip(GstBaseTransform* trans, GstBuffer* buf) {
  auto* self = AT_SKEL_RETARGET(trans);
  at::Skeleton source;
  std::string why;
  if (!at_skeleton_from_buffer(buf, *self->format->layout, source, why)) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("frame %" G_GUINT64_FORMAT ": %s", self->frames, why.c_str()), (nullptr));
    return GST_FLOW_ERROR;
  }
  if (!why.empty()) GST_WARNING_OBJECT(self, "frame %" G_GUINT64_FORMAT ": %s", self->frames, why.c_str());
  if (!*self->retargeter) {
    /* No target given: the first frame with a whole body is the target. */
    const at::BoneLengths own = at::measureBoneLengths(source);
    if (own.legLength() <= 0) {
      self->frames++;
      return GST_FLOW_OK;
    }
    at::RetargetOptions o = retarget_options(*self->settings);
    *self->target = own;
    try {
      self->retargeter->reset(new at::Retargeter(own, o));
    } catch (const std::exception& e) {
      GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("cannot retarget: %s", e.what()), (nullptr));
      return GST_FLOW_ERROR;
    }
    GST_INFO_OBJECT(self, "no target given: using the source's own bones (leg %.3f m)", own.legLength());
  }
  if (GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_DISCONT) && self->frames > 0) reset_temporal_state(self, "discont");
  const double dt = self->format->fps_n > 0 ? static_cast<double>(self->format->fps_d) / self->format->fps_n
                    : GST_BUFFER_DURATION_IS_VALID(buf) ? GST_BUFFER_DURATION(buf) / 1e9
                                                        : 1.0 / 30.0;
  const bool noPerson = source.empty();
  // The source's own contacts where it says them (poseestimate's, from the image and the world).
  const AtFootContactsMeta* said = at_buffer_get_foot_contacts_meta(buf);
  const at::FootContacts planted{{said && said->planted[0], said && said->planted[1]}};
  at::Skeleton out = (*self->retargeter)->process(source, dt, said ? &planted : nullptr);
  if (out.empty() && !noPerson)
    GST_DEBUG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": no ankles, passed on as no person", self->frames);
  if (out.empty()) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_GAP);
  const auto& c = (*self->retargeter)->contacts();
  for (int side = 0; side < 2; ++side) self->contact_frames[side] += c.planted[side];
  /* The feet it held, for smplposegen to keep where they are. */
  if (AtFootContactsMeta* m = at_buffer_get_foot_contacts_meta(buf))
    for (int side = 0; side < 2; ++side) m->planted[side] = c.planted[side];
  else if (!out.empty())
    at_buffer_add_foot_contacts_meta(buf, c);
  GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT " contacts L=%d R=%d", self->frames, c.planted[0], c.planted[1]);
  at_skeleton_buffer_fill(buf, out);
  AtImageJointsMeta* seen = at_buffer_get_image_joints_meta(buf);
  const at::RetargetOptions& o = self->settings->options;
  if (seen && (out.empty() || o.trajectory != at::TrajectoryMode::Keep || o.startPoint)) {
    /* Moved into the target's place (fit, in-place, a start position): the camera moves with the
     * body as a whole, so the retargeted joints project where the source's were. Kept in the
     * source's own place, the camera stays: it is that world's, the one a render in the source
     * camera uses. */
    const std::optional<at::Similarity> moved = out.empty() ? std::nullopt : at::similarityBetween(source, out);
    if (moved) {
      GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": the body moved by scale %.3f, %.3f m", self->frames, moved->scale,
                     moved->translation.norm());
      *seen->camera = at::movedWithWorld(*seen->camera, moved->scale, moved->rotation, moved->translation);
    }
    else gst_buffer_remove_meta(buf, &seen->meta);
  }
  self->frames++;
  return GST_FLOW_OK;
}

static gboolean at_skel_retarget_sink_event(GstBaseTransform* trans, GstEvent* event) {
  auto* self = AT_SKEL_RETARGET(trans);
  if (GST_EVENT_TYPE(event) == GST_EVENT_FLUSH_STOP) reset_temporal_state(self, "flush-stop");
  if (GST_EVENT_TYPE(event) == GST_EVENT_SEGMENT) reset_temporal_state(self, "segment");
  return GST_BASE_TRANSFORM_CLASS(at_skel_retarget_parent_class)->sink_event(trans, event);
}

static gboolean at_skel_retarget_start(GstBaseTransform* trans) {
  auto* self = AT_SKEL_RETARGET(trans);
  if (!self->settings->error.empty()) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("invalid target: %s", self->settings->error.c_str()), (nullptr));
    return FALSE;
  }
  self->frames = 0;
  self->contact_frames[0] = self->contact_frames[1] = 0;
  return TRUE;
}

static gboolean at_skel_retarget_stop(GstBaseTransform* trans) {
  auto* self = AT_SKEL_RETARGET(trans);
  GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " frames, planted frames L=%" G_GUINT64_FORMAT " R=%" G_GUINT64_FORMAT,
                  self->frames, self->contact_frames[0], self->contact_frames[1]);
  reset_temporal_state(self, "ready");
  self->retargeter->reset();
  self->target->reset();
  self->format->layout = nullptr;
  return TRUE;
}

static bool parse_start_position(const std::string& text, std::optional<Eigen::Vector2d>& out) {
  if (text.empty()) {
    out.reset();
    return true;
  }
  const auto comma = text.find(',');
  double x, z;
  if (comma == std::string::npos || !at::parseFiniteDouble(text.substr(0, comma), x) ||
      !at::parseFiniteDouble(text.substr(comma + 1), z) || std::abs(x) > 1e4 || std::abs(z) > 1e4)
    return false;
  out = Eigen::Vector2d(x, z);
  return true;
}

static void at_skel_retarget_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_SKEL_RETARGET(object);
  AtSkelRetargetSettings& s = *self->settings;
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_TARGET_SKELETON: {
      const gchar* v = g_value_get_string(value);
      s.target_skeleton = v ? v : "";
      validate_settings(self);
      break;
    }
    case PROP_TARGET: {
      const std::string dir = g_value_get_string(value) ? g_value_get_string(value) : "";
      if (dir.empty()) {  // no target: nor its floor, facing and camera
        s.target.clear();
        s.options.floorHeight.reset();
        s.options.startYaw.reset();
        s.floor_view.reset();
        break;
      }
      try {
        const at::TargetProfile p = at::loadTargetProfile(dir);
        s.target = dir;
        s.target_model = "default";
        s.target_shape = p.shapeText();
        s.start_point = Eigen::Vector2d(p.floorAnchor.x(), p.floorAnchor.z());
        s.start_position = std::to_string(p.floorAnchor.x()) + "," + std::to_string(p.floorAnchor.z());
        /* Its floor, the way it faced, and what its photo's camera sees (trajectory=fit). */
        const at::TargetView& main = p.views.at(p.mainView);
        const Eigen::Vector3d facing = at::bodyFacing(main.pose);
        s.options.floorHeight = p.floorAnchor.y();
        s.options.ankleHeight = p.ankleHeight;
        s.options.startYaw = std::atan2(facing.x(), facing.z());
        s.floor_view = std::make_shared<const at::FloorView>(main.camera, p.stature, *s.start_point, p.floorAnchor.y());
        validate_settings(self);
      } catch (const std::exception& e) {
        GST_WARNING_OBJECT(self, "target %s: %s", dir.c_str(), e.what());
        g_warning("skelretarget: %s", e.what());
      }
      break;
    }
    case PROP_TARGET_FRAME:
      s.target_frame = g_value_get_int(value);
      validate_settings(self);
      break;
    case PROP_TARGET_MODEL:
      s.target_model = g_value_get_string(value) ? g_value_get_string(value) : "";
      validate_settings(self);
      break;
    case PROP_TARGET_SHAPE:
      s.target_shape = g_value_get_string(value) ? g_value_get_string(value) : "";
      validate_settings(self);
      break;
    case PROP_BONE_LENGTHS: {
      const gchar* v = g_value_get_string(value);
      s.bone_lengths = v ? v : "";
      validate_settings(self);
      break;
    }
    case PROP_ROOT: s.options.root = static_cast<at::RetargetRoot>(g_value_get_enum(value)); break;
    case PROP_START_POSITION: {
      const gchar* v = g_value_get_string(value);
      std::optional<Eigen::Vector2d> p;
      if (parse_start_position(v ? v : "", p)) {
        s.start_position = v ? v : "";
        s.start_point = p;
      } else {
        GST_WARNING_OBJECT(self, "start-position '%s' is not X,Z in metres: ignored", v);
        g_warning("skelretarget: start-position '%s' is not X,Z in metres", v);
      }
      break;
    }
    case PROP_FOOT_LOCK: s.options.footLock = g_value_get_boolean(value); break;
    case PROP_CONTACT_HEIGHT: s.options.contact.heightFraction = g_value_get_double(value); break;
    case PROP_CONTACT_SPEED: s.options.contact.speedFraction = g_value_get_double(value); break;
    case PROP_BLEND_FRAMES: s.options.contact.blendFrames = g_value_get_int(value); break;
    case PROP_SMOOTHING: s.options.smoothing = g_value_get_double(value); break;
    case PROP_TRAJECTORY: s.options.trajectory = static_cast<at::TrajectoryMode>(g_value_get_enum(value)); break;
    case PROP_FIXED_POINT: s.options.fixedPoint = static_cast<at::FixedPoint>(g_value_get_enum(value)); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void at_skel_retarget_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_SKEL_RETARGET(object);
  const AtSkelRetargetSettings& s = *self->settings;
  GST_OBJECT_LOCK(self);
  switch (id) {
    case PROP_TARGET_SKELETON: g_value_set_string(value, s.target_skeleton.empty() ? nullptr : s.target_skeleton.c_str()); break;
    case PROP_TARGET_FRAME: g_value_set_int(value, s.target_frame); break;
    case PROP_TARGET_MODEL: g_value_set_string(value, s.target_model.empty() ? nullptr : s.target_model.c_str()); break;
    case PROP_TARGET: g_value_set_string(value, s.target.empty() ? nullptr : s.target.c_str()); break;
    case PROP_TARGET_SHAPE: g_value_set_string(value, s.target_shape.empty() ? nullptr : s.target_shape.c_str()); break;
    case PROP_BONE_LENGTHS: g_value_set_string(value, s.bone_lengths.empty() ? nullptr : s.bone_lengths.c_str()); break;
    case PROP_ROOT: g_value_set_enum(value, static_cast<gint>(s.options.root)); break;
    case PROP_START_POSITION: g_value_set_string(value, s.start_position.empty() ? nullptr : s.start_position.c_str()); break;
    case PROP_FOOT_LOCK: g_value_set_boolean(value, s.options.footLock); break;
    case PROP_CONTACT_HEIGHT: g_value_set_double(value, s.options.contact.heightFraction); break;
    case PROP_CONTACT_SPEED: g_value_set_double(value, s.options.contact.speedFraction); break;
    case PROP_BLEND_FRAMES: g_value_set_int(value, s.options.contact.blendFrames); break;
    case PROP_SMOOTHING: g_value_set_double(value, s.options.smoothing); break;
    case PROP_TRAJECTORY: g_value_set_enum(value, static_cast<gint>(s.options.trajectory)); break;
    case PROP_FIXED_POINT: g_value_set_enum(value, static_cast<gint>(s.options.fixedPoint)); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void at_skel_retarget_finalize(GObject* object) {
  auto* self = AT_SKEL_RETARGET(object);
  delete self->settings;
  delete self->format;
  delete self->retargeter;
  delete self->target;
  delete self->target_rest;
  G_OBJECT_CLASS(at_skel_retarget_parent_class)->finalize(object);
}

static void at_skel_retarget_class_init(GstSkelRetargetClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  auto* trans_class = GST_BASE_TRANSFORM_CLASS(klass);
  gobject_class->set_property = at_skel_retarget_set_property;
  gobject_class->get_property = at_skel_retarget_get_property;
  gobject_class->finalize = at_skel_retarget_finalize;

  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(gobject_class, PROP_TARGET,
      g_param_spec_string("target", "Target profile",
                          "Target profile folder (actiontransfer target): its body's bones and shape, and the feet start "
                          "where the target stood", nullptr, flags));
  g_object_class_install_property(gobject_class, PROP_TARGET_SKELETON,
      g_param_spec_string("target-skeleton", "Target skeleton",
                          "Motion file (BVH, TRC, JSON) whose skeleton gives the target's bone lengths", nullptr, flags));
  g_object_class_install_property(gobject_class, PROP_TARGET_FRAME,
      g_param_spec_int("target-frame", "Target frame", "Frame of target-skeleton to measure (negative: from the end)",
                       -1000000, 1000000, 0, flags));
  g_object_class_install_property(gobject_class, PROP_TARGET_MODEL,
      g_param_spec_string("target-model", "Target body model",
                          "Body model file (.atbm or SMPL .npz, 'default' for the built one) whose rest skeleton is the "
                          "target; its angles at branching joints are kept so smplposegen can fit the result exactly",
                          nullptr, flags));
  g_object_class_install_property(gobject_class, PROP_TARGET_SHAPE,
      g_param_spec_string("target-shape", "Target shape", "Shape parameters for target-model, NAME=VALUE,...", nullptr, flags));
  g_object_class_install_property(gobject_class, PROP_BONE_LENGTHS,
      g_param_spec_string("bone-lengths", "Bone lengths",
                          "Explicit bone lengths in metres, JOINT=LENGTH,... (the bone ending at JOINT; overrides "
                          "target-skeleton)", nullptr, flags));
  g_object_class_install_property(gobject_class, PROP_ROOT,
      g_param_spec_enum("root", "Root", "Joint the kinematic tree is rebuilt from", AT_TYPE_RETARGET_ROOT,
                        static_cast<gint>(DEFAULT_ROOT), flags));
  g_object_class_install_property(gobject_class, PROP_START_POSITION,
      g_param_spec_string("start-position", "Start position",
                          "X,Z (metres) on the floor where the feet midpoint starts; empty: where the source's started",
                          nullptr, flags));
  g_object_class_install_property(gobject_class, PROP_FOOT_LOCK,
      g_param_spec_boolean("foot-lock", "Foot lock", "Hold planted feet still (no skating)", DEFAULT_FOOT_LOCK, flags));
  g_object_class_install_property(gobject_class, PROP_CONTACT_HEIGHT,
      g_param_spec_double("contact-height", "Contact height",
                          "A foot is planted when its ankle is within this fraction of the leg length above its floor level", 0.0, 0.5,
                          DEFAULT_CONTACT_HEIGHT, flags));
  g_object_class_install_property(gobject_class, PROP_CONTACT_SPEED,
      g_param_spec_double("contact-speed", "Contact speed",
                          "... and slower than this many leg lengths per second", 0.0, 5.0, DEFAULT_CONTACT_SPEED, flags));
  g_object_class_install_property(gobject_class, PROP_BLEND_FRAMES,
      g_param_spec_int("blend-frames", "Blend frames", "Frames over which a foot lock fades in (it fades out over 0.2 s)", 1, 120,
                       DEFAULT_BLEND_FRAMES, flags));
  g_object_class_install_property(gobject_class, PROP_SMOOTHING,
      g_param_spec_double("smoothing", "Smoothing",
                          "Weight of the previous frame's bone directions (0 = off, 0.95 = strongest)", 0.0, 0.95,
                          DEFAULT_SMOOTHING, flags));

  g_object_class_install_property(gobject_class, PROP_TRAJECTORY,
      g_param_spec_enum("trajectory", "Trajectory",
                        "Where the motion goes over the floor. fit: from where the target stood, on its floor, turned "
                        "to face as it did, and kept where the target's camera sees the whole body (steps that would "
                        "leave the picture are shortened near its edge); keep: the motion's own path and heading; "
                        "in-place: as fit without travel. Without a target (no floor, facing or camera) fit is keep, "
                        "and in-place keeps the pelvis over its start", AT_TYPE_TRAJECTORY_MODE, static_cast<gint>(DEFAULT_TRAJECTORY), flags));
  g_object_class_install_property(gobject_class, PROP_FIXED_POINT,
      g_param_spec_enum("fixed-point", "Fixed point",
                        "What follows the source's path, scaled by the legs' ratio: feet (their midpoint, the paper's, "
                        "for motion capture) or pelvis (for a video source, whose pelvis is steadier than its feet)",
                        AT_TYPE_FIXED_POINT, static_cast<gint>(DEFAULT_FIXED_POINT), flags));

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Skeleton retargeting", "Filter/Skeleton",
                                        "Gives a skeleton stream a target's bone lengths, keeping the motion",
                                        "actiontransfer developers");
  trans_class->set_caps = at_skel_retarget_set_caps;
  trans_class->transform_ip = at_skel_retarget_transform_ip;
  trans_class->sink_event = at_skel_retarget_sink_event;
  trans_class->start = at_skel_retarget_start;
  trans_class->stop = at_skel_retarget_stop;
  trans_class->passthrough_on_same_caps = FALSE;
  GST_DEBUG_CATEGORY_INIT(skelretarget_debug, "skelretarget", 0, "skeleton retargeting");
  gst_type_mark_as_plugin_api(AT_TYPE_RETARGET_ROOT, static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(AT_TYPE_TRAJECTORY_MODE, static_cast<GstPluginAPIFlags>(0));
}

static void at_skel_retarget_init(GstSkelRetarget* self) {
  self->settings = new AtSkelRetargetSettings();
  self->settings->options.root = DEFAULT_ROOT;
  self->settings->options.footLock = DEFAULT_FOOT_LOCK;
  self->settings->options.contact.heightFraction = DEFAULT_CONTACT_HEIGHT;
  self->settings->options.contact.speedFraction = DEFAULT_CONTACT_SPEED;
  self->settings->options.contact.blendFrames = DEFAULT_BLEND_FRAMES;
  self->settings->options.smoothing = DEFAULT_SMOOTHING;
  self->settings->options.trajectory = DEFAULT_TRAJECTORY;
  self->settings->options.fixedPoint = DEFAULT_FIXED_POINT;
  self->format = new AtSkeletonFormat();
  self->retargeter = new std::unique_ptr<at::Retargeter>();
  self->target = new std::optional<at::BoneLengths>();
  self->target_rest = new std::optional<at::Skeleton>();
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
}
