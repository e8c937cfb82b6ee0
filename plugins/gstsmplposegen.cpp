/**
 * SECTION:element-smplposegen
 *
 * Turns skeletons into body-model poses (the paper's "Body Model Generation"): per frame, the
 * joint rotations and root translation that put the body model's joints on the skeleton's,
 * warm-started from and held near the previous frame's pose (the paper's temporal connection).
 * The skeleton should have the model's bones (skelretarget target-model=...). A frame without a
 * person repeats the last pose with the GAP flag. Where a skeleton buffer carries image joints
 * and their camera (AtImageJointsMeta: poseestimate's on the video path) and image-weight is set
 * (0.1), the pose also brings the model's joints onto those pixels (the paper's eq. 10), so a
 * render in that camera lies over the person seen: for the source's own person (an evaluation).
 * Off by default: the pixels are the source's body, frame by frame, and would shake a target's
 * body out of the steadied, foot-held skeleton. The pelvis, and the feet an AtFootContactsMeta says
 * planted (skelretarget's), count more than the other joints: where the model cannot follow
 * every joint, the miss goes to the limbs, not to the body's path and its standing feet.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=131_01.bvh ! motionparse ! skelretarget target-model=makehuman.atbm ! smplposegen ! motionenc ! filesink location=poses.json
 * ]|
 */
#include "gstsmplposegen.h"

#include <optional>

#include "body/model_file.h"
#include "bodyposestream.h"
#include "fit/view_fit.h"
#include "footcontactsmeta.h"
#include "imagejointsmeta.h"
#include "rate_preference.h"
#include "target/target_profile.h"

GST_DEBUG_CATEGORY_STATIC(smplposegen_debug);
#define GST_CAT_DEFAULT smplposegen_debug

enum { PROP_0, PROP_MODEL, PROP_SHAPE, PROP_TEMPORAL_WEIGHT, PROP_PRIOR, PROP_PRIOR_WEIGHT, PROP_TARGET, PROP_IMAGE_WEIGHT };
#define DEFAULT_TEMPORAL_WEIGHT 0.05
#define DEFAULT_PRIOR_WEIGHT 1e-5
#define DEFAULT_IMAGE_WEIGHT 0.0

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS,
    GST_STATIC_CAPS(AT_SKELETON_MEDIA_TYPE ", layout=(string)" AT_SKELETON_LAYOUTS
                                           ", joints=(int)[1,64], space=(string)world, framerate=(fraction)[0/1,MAX]"));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(AT_BODY_POSE_CAPS));

G_DEFINE_TYPE(GstSmplPoseGen, at_smpl_pose_gen, GST_TYPE_ELEMENT);

std::string at_default_body_model_path() {
  const char* env = g_getenv("ACTIONTRANSFER_MODEL");
  return env ? env : AT_DEFAULT_MODEL;
}

static void reset_temporal_state(GstSmplPoseGen* self, const char* why) {
  GST_DEBUG_OBJECT(self, "reset (%s)", why);
  if (*self->fitter) (*self->fitter)->reset();
}

static gboolean start(GstSmplPoseGen* self) {
  const std::string path = self->settings->model.empty() ? at_default_body_model_path() : self->settings->model;
  try {
    self->model->reset(new at::BodyModel(at::loadAnyBodyModel(path)));
    *self->shape = at::parseShapeParameters(**self->model, self->settings->shape);
    at::PoseFitOptions o;
    o.temporalWeight = self->settings->temporal_weight;
    o.priorWeight = self->settings->prior_weight;
    /* The pose prior: a named file must load; the built default is used when it is there. */
    const std::string& prior = self->settings->prior;
    self->prior->reset();
    if (prior != "none") {
      const std::string file = prior.empty() ? (g_getenv("ACTIONTRANSFER_PRIOR") ? g_getenv("ACTIONTRANSFER_PRIOR") : AT_DEFAULT_PRIOR) : prior;
      if (!prior.empty() || g_file_test(file.c_str(), G_FILE_TEST_EXISTS)) self->prior->reset(new at::PosePrior(at::loadPosePrior(file)));
      else GST_WARNING_OBJECT(self, "no pose prior at %s: fitting without one", file.c_str());
    }
    o.prior = self->prior->get();
    self->fitter->reset(new at::PoseFitter(**self->model, *self->shape, o));
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("%s", e.what()), ("body model %s", path.c_str()));
    return FALSE;
  }
  GST_INFO_OBJECT(self, "body model %s (%s), %zu shape parameters", path.c_str(), (*self->model)->name.c_str(),
                  self->shape->size());
  self->frames = 0;
  self->held = 0;
  self->with_image = 0;
  self->image_error = 0;
  *self->last = at::PoseFit();
  return TRUE;
}

static GstFlowReturn at_smpl_pose_gen_chain(GstPad*, GstObject* parent, GstBuffer* buf) {
  auto* self = AT_SMPL_POSE_GEN(parent);
  if (!self->have_format || !*self->fitter) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("no skeleton caps before the first buffer"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  at::Skeleton s;
  std::string why;
  if (!at_skeleton_from_buffer(buf, *self->in->layout, s, why)) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("frame %" G_GUINT64_FORMAT ": %s", self->frames, why.c_str()), (nullptr));
    return GST_FLOW_ERROR;
  }
  if (!why.empty()) GST_WARNING_OBJECT(self, "frame %" G_GUINT64_FORMAT ": %s", self->frames, why.c_str());
  if (GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_DISCONT) && self->frames > 0) reset_temporal_state(self, "discont");

  const bool noPerson = s.empty();
  if (!noPerson) {
    const AtImageJointsMeta* seen = self->settings->image_weight > 0 ? at_buffer_get_image_joints_meta(buf) : nullptr;
    std::optional<at::ImageJoints> image;
    if (seen && seen->image->layout == self->in->layout)
      image = at::imageJointsOf(*seen->image, *seen->camera, self->settings->image_weight);
    /* The feet skelretarget held (or the source said planted) stay where the skeleton has them. */
    const AtFootContactsMeta* said = at_buffer_get_foot_contacts_meta(buf);
    const at::FootContacts planted{{said && said->planted[0], said && said->planted[1]}};
    *self->last = (*self->fitter)->fit(s, image ? &*image : nullptr, said ? &planted : nullptr);
    if (image) {
      self->with_image++;
      self->image_error += at::imageJointsError(*image, self->last->joints);
    }
    if (self->frames == 0 && self->last->rmsError > 0.1)
      GST_ELEMENT_WARNING(self, STREAM, FORMAT,
                          ("the skeleton does not fit the body model (RMS joint error %.2f m)", self->last->rmsError),
                          ("retarget it to the model's bones first: skelretarget target-model=..."));
  } else {
    self->held++;
  }
  AtBodyPoseFrame f;
  f.shape = *self->shape;
  f.rotations = self->last->pose;
  f.translation = self->last->translation;
  f.joints = self->last->joints;
  GstBuffer* out = at_body_pose_buffer_new(f);
  gst_buffer_copy_into(out, buf, static_cast<GstBufferCopyFlags>(GST_BUFFER_COPY_TIMESTAMPS | GST_BUFFER_COPY_FLAGS), 0, -1);
  if (noPerson) GST_BUFFER_FLAG_SET(out, GST_BUFFER_FLAG_GAP);
  gst_buffer_unref(buf);
  GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": rms %.4f m, %d evaluations", self->frames, self->last->rmsError,
                 self->last->evaluations);
  self->frames++;
  return gst_pad_push(self->srcpad, out);
}

/* A pose per skeleton, at the skeletons' rate: the rate downstream asks for is upstream's to make
 * (rate_preference.h). */
static gboolean at_smpl_pose_gen_sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  if (GST_QUERY_TYPE(query) == GST_QUERY_CAPS) return at_answer_caps_query_with_downstream_rate(pad, AT_SMPL_POSE_GEN(parent)->srcpad, query);
  return gst_pad_query_default(pad, parent, query);
}

static gboolean at_smpl_pose_gen_sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  auto* self = AT_SMPL_POSE_GEN(parent);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps;
      gst_event_parse_caps(event, &caps);
      AtSkeletonFormat f;
      if (!at_skeleton_format_from_caps(caps, f) || !*self->model) {
        gst_event_unref(event);
        return FALSE;
      }
      *self->in = f;
      self->have_format = TRUE;
      gst_event_unref(event);
      GstCaps* out = at_body_pose_caps_new((*self->model)->name, static_cast<int>(self->shape->size()), f.fps_n, f.fps_d);
      const gboolean ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(out));
      gst_caps_unref(out);
      return ok;
    }
    case GST_EVENT_FLUSH_STOP:
      reset_temporal_state(self, "flush-stop");
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_SEGMENT:
      reset_temporal_state(self, "segment");
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS:
      GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " frames, %" G_GUINT64_FORMAT " without a person, %" G_GUINT64_FORMAT
                      " fitted to image joints too (RMS %.1f px)", self->frames, self->held, self->with_image,
                      self->with_image ? self->image_error / self->with_image : 0.0);
      return gst_pad_event_default(pad, parent, event);
    default:
      return gst_pad_event_default(pad, parent, event);
  }
}

static GstStateChangeReturn at_smpl_pose_gen_change_state(GstElement* element, GstStateChange transition) {
  auto* self = AT_SMPL_POSE_GEN(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED && !start(self)) return GST_STATE_CHANGE_FAILURE;
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(at_smpl_pose_gen_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) {
    reset_temporal_state(self, "ready");
    self->have_format = FALSE;
  }
  return ret;
}

static void at_smpl_pose_gen_set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  auto* self = AT_SMPL_POSE_GEN(object);
  switch (id) {
    case PROP_MODEL: self->settings->model = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_SHAPE: self->settings->shape = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_TEMPORAL_WEIGHT: self->settings->temporal_weight = g_value_get_double(value); break;
    case PROP_PRIOR: self->settings->prior = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_PRIOR_WEIGHT: self->settings->prior_weight = g_value_get_double(value); break;
    case PROP_IMAGE_WEIGHT: self->settings->image_weight = g_value_get_double(value); break;
    case PROP_TARGET: {
      const std::string dir = g_value_get_string(value) ? g_value_get_string(value) : "";
      try {
        if (!dir.empty()) self->settings->shape = at::loadTargetProfile(dir).shapeText();
        self->settings->target = dir;
      } catch (const std::exception& e) {
        GST_WARNING_OBJECT(self, "target %s: %s", dir.c_str(), e.what());
        g_warning("smplposegen: %s", e.what());
      }
      break;
    }
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_smpl_pose_gen_get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  auto* self = AT_SMPL_POSE_GEN(object);
  switch (id) {
    case PROP_MODEL: g_value_set_string(value, self->settings->model.c_str()); break;
    case PROP_SHAPE: g_value_set_string(value, self->settings->shape.c_str()); break;
    case PROP_TEMPORAL_WEIGHT: g_value_set_double(value, self->settings->temporal_weight); break;
    case PROP_PRIOR: g_value_set_string(value, self->settings->prior.c_str()); break;
    case PROP_PRIOR_WEIGHT: g_value_set_double(value, self->settings->prior_weight); break;
    case PROP_TARGET: g_value_set_string(value, self->settings->target.c_str()); break;
    case PROP_IMAGE_WEIGHT: g_value_set_double(value, self->settings->image_weight); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

static void at_smpl_pose_gen_finalize(GObject* object) {
  auto* self = AT_SMPL_POSE_GEN(object);
  delete self->fitter;  // before the model and prior it refers to
  delete self->model;
  delete self->prior;
  delete self->settings;
  delete self->shape;
  delete self->in;
  delete self->last;
  G_OBJECT_CLASS(at_smpl_pose_gen_parent_class)->finalize(object);
}

static void at_smpl_pose_gen_class_init(GstSmplPoseGenClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = at_smpl_pose_gen_set_property;
  gobject_class->get_property = at_smpl_pose_gen_get_property;
  gobject_class->finalize = at_smpl_pose_gen_finalize;
  element_class->change_state = at_smpl_pose_gen_change_state;
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(gobject_class, PROP_MODEL,
      g_param_spec_string("model", "Body model", "Body model file (.atbm, or an SMPL .npz); empty: ACTIONTRANSFER_MODEL or the built MakeHuman model",
                          "", flags));
  g_object_class_install_property(gobject_class, PROP_SHAPE,
      g_param_spec_string("shape", "Shape", "Shape parameters, NAME=VALUE,... (see actiontransfer model info)", "", flags));
  g_object_class_install_property(gobject_class, PROP_TEMPORAL_WEIGHT,
      g_param_spec_double("temporal-weight", "Temporal weight", "Pull towards the previous frame's pose (0 = per-frame fits)",
                          0.0, 10.0, DEFAULT_TEMPORAL_WEIGHT, flags));
  g_object_class_install_property(gobject_class, PROP_PRIOR,
      g_param_spec_string("prior", "Pose prior",
                          "Gaussian-mixture pose prior (actiontransfer model prior); empty: ACTIONTRANSFER_PRIOR or the "
                          "built one; none: no prior", "", flags));
  g_object_class_install_property(gobject_class, PROP_PRIOR_WEIGHT,
      g_param_spec_double("prior-weight", "Prior weight", "Weight of the pose prior (the paper's lambda_theta)", 0.0, 1.0,
                          DEFAULT_PRIOR_WEIGHT, flags));
  g_object_class_install_property(gobject_class, PROP_TARGET,
      g_param_spec_string("target", "Target profile", "Target profile folder (actiontransfer target): its body's shape", "",
                          flags));
  g_object_class_install_property(gobject_class, PROP_IMAGE_WEIGHT,
      g_param_spec_double("image-weight", "Image-joint weight",
                          "Weight of the image joints buffers carry (poseestimate's, with their camera): the paper's "
                          "lambda_2d; 0: fit the 3D joints only (the pixels are the source's body, frame by frame, "
                          "unsteadied); 0.1 overlays the source's own person in its camera", 0.0, 10.0, DEFAULT_IMAGE_WEIGHT, flags));
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(element_class, "Skeleton to body pose", "Filter/Skeleton",
                                        "Fits a body model's pose to each skeleton frame", "actiontransfer developers");
  GST_DEBUG_CATEGORY_INIT(smplposegen_debug, "smplposegen", 0, "skeleton to body pose");
}

static void at_smpl_pose_gen_init(GstSmplPoseGen* self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, at_smpl_pose_gen_chain);
  gst_pad_set_event_function(self->sinkpad, at_smpl_pose_gen_sink_event);
  gst_pad_set_query_function(self->sinkpad, at_smpl_pose_gen_sink_query);
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
  self->settings = new AtSmplPoseGenSettings{"", "", DEFAULT_TEMPORAL_WEIGHT, "", DEFAULT_PRIOR_WEIGHT, "", DEFAULT_IMAGE_WEIGHT};
  self->prior = new std::unique_ptr<at::PosePrior>();
  self->model = new std::unique_ptr<at::BodyModel>();
  self->shape = new std::vector<double>();
  self->fitter = new std::unique_ptr<at::PoseFitter>();
  self->in = new AtSkeletonFormat();
  self->have_format = FALSE;
  self->last = new at::PoseFit();
}
