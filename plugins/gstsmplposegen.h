#pragma once

#include <gst/gst.h>

#include <memory>
#include <string>

#include "body/body_model.h"
#include "fit/pose_fitter.h"
#include "fit/pose_prior.h"
#include "skeletonstream.h"

G_BEGIN_DECLS
#define AT_TYPE_SMPL_POSE_GEN (at_smpl_pose_gen_get_type())
G_DECLARE_FINAL_TYPE(GstSmplPoseGen, at_smpl_pose_gen, AT, SMPL_POSE_GEN, GstElement)
G_END_DECLS

struct AtSmplPoseGenSettings {
  std::string model;        // body model file; empty: ACTIONTRANSFER_MODEL or the built one
  std::string shape;        // "height=0.6,weight=0.4"
  double temporal_weight;
  std::string prior;        // pose prior file; empty: the built one if there is one; "none": off
  double prior_weight;
  std::string target;       // a target profile folder: its shape
  double image_weight;      // the image-joint term (eq. 10) where buffers carry image joints; 0: 3D only
};

struct _GstSmplPoseGen {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  AtSmplPoseGenSettings* settings;
  std::unique_ptr<at::BodyModel>* model;
  std::vector<double>* shape;
  std::unique_ptr<at::PoseFitter>* fitter;
  std::unique_ptr<at::PosePrior>* prior;
  AtSkeletonFormat* in;
  gboolean have_format;
  at::PoseFit* last;
  guint64 frames;
  guint64 held;
  guint64 with_image;       // frames fitted with image joints too
  double image_error;       // the sum of their RMS pixel errors
};
