// actiontransfer: the command-line tool. Each subcommand builds a GStreamer pipeline of the
// project's elements (registered in-process, no GST_PLUGIN_PATH needed) and runs it.
#include <gst/gst.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli.h"
#include "plugin.h"
#include <opencv2/imgcodecs.hpp>

#include "motion/motion_stream.h"
#include "body/makehuman.h"
#include "common/error.h"
#include "body/model_file.h"
#include "body/obj_export.h"
#include "fit/pose_fitter.h"
#include "fit/pose_prior.h"
#include "skeleton/retarget.h"
#include "render/mesh_sheet.h"
#include "render/skeleton_sheet.h"
#include "skeleton/layout.h"

namespace {

const char* kUsage =
    "actiontransfer: move a motion onto a target person.\n"
    "\n"
    "Usage: actiontransfer COMMAND [OPTIONS]\n"
    "\n"
    "Commands:\n"
    "  retarget   give a motion (BVH, TRC, JSON) a target's bone lengths; write BVH or JSON\n"
    "  info FILE  what a motion file holds: format, frames, rate, scale, joint mapping\n"
    "  preview    draw motion files side by side into a PNG, to look at\n"
    "  model      the body model: build it from MakeHuman assets, print it, export meshes\n"
    "  target     photos of a person -> a target profile (pose, camera, UV texture, background)\n"
    "  transfer   a target profile + a motion file or video -> a video of the target moving\n"
    "  eval       measure a target: texture sharpness; self-reenactment against real frames\n"
    "  refine     a motion made to agree with calibrated videos of its performer (silhouettes)\n"
    "  track      the people in a video, with the numbers --person takes\n"
    "  batch      a list of transfers, N at a time, resumable, shared out by a cluster's job array\n"
    "  live       a camera drives the target as it comes: to a window, a file, RTP or a virtual camera\n"
    "  layouts    list the joint layouts and their joints\n"
    "  help CMD   show a command's options and examples\n"
    "\n"
    "--verbose (with any command) also shows the libraries' own log lines (OpenCV, GStreamer).\n";

const char* kRetargetUsage =
    "Usage: actiontransfer retarget --motion FILE [--target-skeleton FILE] -o OUT.{bvh,json} [OPTIONS]\n"
    "\n"
    "Keeps the motion's bone directions, takes the target's bone lengths (the paper's skeleton\n"
    "transfer), anchors the feet midpoint on the motion's trajectory scaled to the target's legs,\n"
    "and locks planted feet so they do not skate.\n"
    "\n"
    "Options:\n"
    "  --motion FILE           source motion: BVH, TRC or actiontransfer JSON\n"
    "  --target-skeleton FILE  target body: any motion file; one frame gives the bone lengths\n"
    "  --target-frame N        frame of the target file to measure (default 0, -1 = last)\n"
    "  --bone-lengths SPEC     explicit lengths, JOINT=METRES,... (override the target file)\n"
    "  --layout NAME           joint layout of the output (default smpl-24; see 'layouts')\n"
    "  --root left-foot|pelvis joint the skeleton is rebuilt from (default left-foot)\n"
    "  --start-position X,Z    where on the floor the feet midpoint starts (default: the motion's)\n"
    "  --no-foot-lock          let planted feet move as the retargeted motion moves them\n"
    "  --smoothing S           smooth bone directions over time, 0 (off) .. 0.95\n"
    "  --units U               source units: auto, m, cm, mm, inch, ft, cmu, or metres per unit\n"
    "  --height METRES         scale a BVH source to this stature instead\n"
    "  -o, --output FILE       output file, .bvh or .json (repeat for both)\n"
    "  -q, --quiet             print only errors\n"
    "\n"
    "Examples:\n"
    "  actiontransfer retarget --motion 131_01.bvh --target-skeleton tpose.bvh -o walk.bvh -o walk.json\n"
    "  actiontransfer retarget --motion walk.trc --bone-lengths left_knee=0.45,right_knee=0.45 -o walk.json\n"
    "  actiontransfer retarget --motion dance.bvh --layout h36m-17 --no-foot-lock -o dance_h36m.json\n";


GstElement* make(const char* factory, GstElement* bin, const char* name = nullptr) {
  GstElement* e = gst_element_factory_make(factory, name);
  if (!e) {
    const std::string package = debianPackageOfElement(factory);
    std::fprintf(stderr, "actiontransfer: error: the GStreamer element %s is not installed%s%s\n", factory,
                 package.empty() ? "" : ": install ", package.c_str());
    discardUnfinishedOutputs();
    std::exit(1);
  }
  gst_bin_add(GST_BIN(bin), e);
  return e;
}

bool setEnum(GstElement* e, const char* property, const std::string& nick) {
  GParamSpec* spec = g_object_class_find_property(G_OBJECT_GET_CLASS(e), property);
  GEnumClass* klass = G_ENUM_CLASS(g_type_class_ref(spec->value_type));
  GEnumValue* v = g_enum_get_value_by_nick(klass, nick.c_str());
  if (v) g_object_set(e, property, v->value, nullptr);
  g_type_class_unref(klass);
  return v != nullptr;
}


int cmdRetarget(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2,
                           {"--motion", "--target-skeleton", "--target-frame", "--bone-lengths", "--layout", "--root",
                            "--start-position", "--smoothing", "--units", "--height", "--output"},
                           {"--no-foot-lock", "--quiet"}, kRetargetUsage);
  if (!a.flag("--motion")) usageError("--motion is required", kRetargetUsage);
  if (a.outputs.empty()) usageError("give at least one output with -o FILE.bvh or FILE.json", kRetargetUsage);
  for (const auto& o : a.outputs) {
    const bool bvh = g_str_has_suffix(o.c_str(), ".bvh"), json = g_str_has_suffix(o.c_str(), ".json");
    if (!bvh && !json) usageError("output '" + o + "' must end in .bvh or .json", kRetargetUsage);
  }
  // Any file that can be read in sequence (a named pipe too), not a folder.
  if (!g_file_test(a.get("--motion").c_str(), G_FILE_TEST_EXISTS) || g_file_test(a.get("--motion").c_str(), G_FILE_TEST_IS_DIR)) {
    std::fprintf(stderr, "actiontransfer: error: %s: no such file\n", a.get("--motion").c_str());
    return 1;
  }

  // Every output under a temporary name until the run is complete; none may be an input.
  std::vector<std::unique_ptr<OutputFile>> files;
  try {
    for (const auto& o : a.outputs)
      if (std::count(a.outputs.begin(), a.outputs.end(), o) > 1) usageError("-o " + o + " is given twice", kRetargetUsage);
    for (const auto& o : a.outputs) {
      files.push_back(std::make_unique<OutputFile>(o, std::vector<std::string>{a.get("--motion"), a.get("--target-skeleton")}));
    }
  } catch (const PipelineFailure& e) {
    std::fprintf(stderr, "actiontransfer: error: %s\n", e.what());
    return 1;
  }

  GstElement* pipeline = gst_pipeline_new("retarget");
  GstElement* src = make("filesrc", pipeline, "input");
  GstElement* parse = make("motionparse", pipeline);
  GstElement* retarget = make("skelretarget", pipeline);
  GstElement* tee = make("tee", pipeline);
  g_object_set(src, "location", a.get("--motion").c_str(), nullptr);
  if (a.flag("--layout") && !setEnum(parse, "layout", a.get("--layout")))
    usageError("unknown layout '" + a.get("--layout") + "' (known: " + at::jointLayoutNames() + ")", kRetargetUsage);
  if (a.flag("--units")) g_object_set(parse, "units", a.get("--units").c_str(), nullptr);
  if (a.flag("--height")) g_object_set(parse, "height", g_ascii_strtod(a.get("--height").c_str(), nullptr), nullptr);
  if (a.flag("--target-skeleton")) g_object_set(retarget, "target-skeleton", a.get("--target-skeleton").c_str(), nullptr);
  if (a.flag("--target-frame")) g_object_set(retarget, "target-frame", std::atoi(a.get("--target-frame").c_str()), nullptr);
  if (a.flag("--bone-lengths")) g_object_set(retarget, "bone-lengths", a.get("--bone-lengths").c_str(), nullptr);
  if (a.flag("--root") && !setEnum(retarget, "root", a.get("--root")))
    usageError("--root must be left-foot or pelvis", kRetargetUsage);
  if (a.flag("--start-position")) g_object_set(retarget, "start-position", a.get("--start-position").c_str(), nullptr);
  if (a.flag("--no-foot-lock")) g_object_set(retarget, "foot-lock", FALSE, nullptr);
  if (a.flag("--smoothing")) {
    const double s = g_ascii_strtod(a.get("--smoothing").c_str(), nullptr);
    if (s < 0 || s > 0.95) usageError("--smoothing must be between 0 and 0.95", kRetargetUsage);
    g_object_set(retarget, "smoothing", s, nullptr);
  }
  gst_element_link_many(src, parse, retarget, tee, nullptr);
  for (std::size_t i = 0; i < a.outputs.size(); ++i) {
    const std::string& o = a.outputs[i];
    GstElement* q = make("queue", pipeline);
    GstElement* enc = make("motionenc", pipeline);
    GstElement* sink = make("filesink", pipeline);
    setEnum(enc, "format", g_str_has_suffix(o.c_str(), ".bvh") ? "bvh" : "json");
    g_object_set(sink, "location", files[i]->writePath().c_str(), nullptr);
    gst_element_link_many(tee, q, enc, sink, nullptr);
  }
  guint64 frames = 0;
  GstPad* pad = gst_element_get_static_pad(retarget, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, countBuffer, &frames, nullptr);
  gst_object_unref(pad);

  try {
    runPipeline(pipeline, {a.get("--motion"), a.outputs.size() == 1 ? a.outputs[0] : ""}, frames);
    for (auto& f : files) f->commit();
  } catch (const PipelineFailure& e) {
    std::fprintf(stderr, "actiontransfer: error: %s\n", e.what());
    gst_object_unref(pipeline);
    return 1;
  }
  gst_object_unref(pipeline);
  if (!a.flag("--quiet"))
    for (const auto& o : a.outputs) std::printf("wrote %s (%" G_GUINT64_FORMAT " frames)\n", o.c_str(), frames);
  return 0;
}

int cmdInfo(int argc, char** argv) {
  if (argc < 3) usageError("info needs a motion file", kUsage);
  const bool framesOnly = argc > 3 && std::string(argv[3]) == "--frames";
  try {
    if (framesOnly) {
      // Body-pose JSON (motionenc's export of smplposegen) counts too.
      std::ifstream probe(argv[2]);
      std::string head(256, '\0');
      probe.read(head.data(), head.size());
      if (head.find("actiontransfer.body-pose") != std::string::npos) {
        std::printf("%zu\n", at::readPoseJson(argv[2]).size());
        return 0;
      }
    }
    const at::SkeletonSequence seq = at::readMotionFile(argv[2]);
    if (framesOnly) {
      std::printf("%zu\n", seq.frames.size());
      return 0;
    }
    const at::Skeleton& s = seq.frames.front();
    double lo = 1e9, hi = -1e9;
    for (int j = 0; j < s.size(); ++j)
      if (s.valid(j)) lo = std::min(lo, s.position[j].y()), hi = std::max(hi, s.position[j].y());
    std::printf("%s\n  frames: %zu at %.6g fps (%.2f s)\n  first frame spans %.3f m in height\n  %s\n", argv[2],
                seq.frames.size(), seq.fps, seq.frames.size() / seq.fps, hi - lo, seq.description.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actiontransfer: error: %s\n", e.what());
    return 1;
  }
}

const char* kPreviewUsage =
    "Usage: actiontransfer preview FILE... -o SHEET.png [--figures N] [--layout NAME]\n"
    "\n"
    "One strip per motion file, all at one scale: a side view along the direction of travel with\n"
    "N figures (default 12) and the path of both ankles in every frame (dots pile up where a foot\n"
    "is planted, smear where it skates). Left limbs blue, right limbs red.\n"
    "\n"
    "Example:\n"
    "  actiontransfer preview 131_01.bvh walk_retargeted.bvh -o walk.png\n";

int cmdPreview(int argc, char** argv) {
  std::vector<std::string> files;
  std::string out, layout = "smpl-24";
  at::SheetOptions o;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kPreviewUsage, stdout);
      return 0;
    }
    if ((a == "-o" || a == "--output" || a == "--figures" || a == "--layout") && i + 1 >= argc)
      usageError(a + " needs a value", kPreviewUsage);
    if (a == "-o" || a == "--output") out = argv[++i];
    else if (a == "--figures") o.figures = std::max(1, std::atoi(argv[++i]));
    else if (a == "--layout") layout = argv[++i];
    else if (a.rfind("-", 0) == 0) usageError("unknown option " + a, kPreviewUsage);
    else files.push_back(a);
  }
  if (files.empty() || out.empty()) usageError("give motion files and -o SHEET.png", kPreviewUsage);
  if (!at::findJointLayout(layout)) usageError("unknown layout '" + layout + "'", kPreviewUsage);
  try {
    std::vector<at::SkeletonSequence> seqs;
    at::MotionReadOptions ro;
    ro.layout = &at::jointLayout(layout);
    refuseOutputOverInputs(out, files);
    for (const auto& f : files) seqs.push_back(at::readMotionFile(f, ro));
    const cv::Mat sheet = at::drawSkeletonSheet(seqs, files, o);
    writeImageFile(out, sheet, files);
    std::printf("wrote %s (%dx%d)\n", out.c_str(), sheet.cols, sheet.rows);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actiontransfer: error: %s\n", e.what());
    return 1;
  }
}

const char* kModelUsage =
    "Usage: actiontransfer model build [--makehuman DIR] -o MODEL.atbm\n"
    "       actiontransfer model info [--model MODEL.atbm]\n"
    "       actiontransfer model prior [--model MODEL.atbm] [--mocap DIR_OR_BVH ...] [--step N] -o PRIOR.json\n"
    "       actiontransfer model export [--model MODEL.atbm] [--shape NAME=VALUE ...] [--pose POSE.json [--frame N]] -o MESH.obj\n"
    "\n"
    "build:  reads MakeHuman's data folder (3dobjs/, targets/, rigs/; default\n"
    "        $ACTIONTRANSFER_MAKEHUMAN, else $ACTIONTRANSFER_DATA/makehuman/makehuman/data) and writes the\n"
    "        compact model file. MakeHuman's assets are CC0: makehumancommunity/makehuman on GitHub.\n"
    "info:   vertices, faces, joints with rest positions, shape parameters with ranges.\n"
    "prior:  fits motion capture (default $ACTIONTRANSFER_DATA/mocap/cmu; every N-th frame, default 4)\n"
    "        with the model and learns the 8-component pose prior smplposegen uses.\n"
    "export: the posed mesh as OBJ with UVs (no --pose: the rest pose), or as a PNG of front and side\n"
    "        views coloured by body part when the name ends in .png. With --pose and no --frame,\n"
    "        every frame, to an output name holding %d (mesh_%04d.obj).\n"
    "        Pose JSON: {\"frames\": [{\"rotations\": [24 x [rx, ry, rz]], \"translation\": [x, y, z]}]}\n"
    "--model: our .atbm, or an SMPL .npz (for users who hold an SMPL licence); default\n"
    "        $ACTIONTRANSFER_MODEL, else the model the build made (" AT_DEFAULT_MODEL ").\n"
    "\n"
    "Examples:\n"
    "  actiontransfer model info\n"
    "  actiontransfer model export --shape height=0.9 --shape weight=0.2 -o tall_thin.obj\n"
    "  actiontransfer model export --pose walk_poses.json -o walk_%04d.obj\n";

// OUTPUT with its one %d (or %0Nd) replaced by the frame number; empty when it has none or
// anything else after a '%' (so a user's name is never used as a printf format).
std::string framePath(const std::string& pattern, int frame) {
  const auto at = pattern.find('%');
  if (at == std::string::npos) return "";
  std::size_t k = at + 1;
  int width = 0;
  while (k < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[k]))) width = width * 10 + (pattern[k++] - '0');
  if (k >= pattern.size() || pattern[k] != 'd' || width > 12 || pattern.find('%', k) != std::string::npos) return "";
  std::string number = std::to_string(frame);
  if (static_cast<int>(number.size()) < width) number.insert(0, width - number.size(), '0');
  return pattern.substr(0, at) + number + pattern.substr(k + 1);
}

std::string defaultModelPath() {
  const char* env = g_getenv("ACTIONTRANSFER_MODEL");
  return env ? env : AT_DEFAULT_MODEL;
}

int cmdModel(int argc, char** argv) {
  if (argc < 3 || !std::strcmp(argv[2], "--help") || !std::strcmp(argv[2], "-h")) {
    std::fputs(kModelUsage, argc < 3 ? stderr : stdout);
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  std::string model = defaultModelPath(), out, pose, makehuman;
  int frame = -1;
  std::vector<std::string> shape;  // NAME=VALUE entries of --shape
  std::vector<std::string> mocap;
  int step = 4;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kModelUsage, stdout);
      return 0;
    }
    if (i + 1 >= argc) usageError(a + " needs a value", kModelUsage);
    const std::string v = argv[++i];
    if (a == "--model") model = v;
    else if (a == "-o" || a == "--output") out = v;
    else if (a == "--pose") pose = v;
    else if (a == "--frame") frame = std::atoi(v.c_str());
    else if (a == "--makehuman") makehuman = v;
    else if (a == "--mocap") mocap.push_back(v);
    else if (a == "--step") step = std::max(1, std::atoi(v.c_str()));
    else if (a == "--shape") shape.push_back(v);
    else usageError("unknown option " + a, kModelUsage);
  }
  try {
    if (sub == "build") {
      if (out.empty()) usageError("build needs -o MODEL.atbm", kModelUsage);
      if (makehuman.empty()) {
        const char* mh = g_getenv("ACTIONTRANSFER_MAKEHUMAN");
        const char* data = g_getenv("ACTIONTRANSFER_DATA");
        makehuman = mh ? mh : std::string(data ? data : "../shared/data") + "/makehuman/makehuman/data";
      }
      OutputFile file(out, {});
      const at::BodyModel m = at::importMakeHuman(makehuman);
      try {
        at::saveBodyModel(m, file.writePath());
      } catch (const at::InputError&) {
        throw at::InputError(out, 0, "cannot write the model file");
      }
      file.commit();
      std::printf("wrote %s: %d skin vertices, %zu triangles, %zu shape directions\n", out.c_str(), m.skinVertices,
                  m.triangles.size(), m.shapeDirections.size());
      return 0;
    }
    refuseOutputOverInputs(out, {model, pose});
    const at::BodyModel m = at::loadAnyBodyModel(model);
    std::string shapeText;
    for (const auto& entry : shape) shapeText += entry + ",";
    std::vector<double> values;
    try {
      values = at::parseShapeParameters(m, shapeText);
    } catch (const std::invalid_argument& e) {
      usageError(e.what(), kModelUsage);
    }
    const at::Vertices shaped = at::shapedVertices(m, values);
    const at::JointPositions rest = at::regressJoints(m, shaped);
    if (sub == "prior") {
      if (out.empty()) usageError("prior needs -o PRIOR.json", kModelUsage);
      if (mocap.empty()) {
        const char* data = g_getenv("ACTIONTRANSFER_DATA");
        mocap.push_back(std::string(data ? data : "../shared/data") + "/mocap/cmu");
      }
      std::vector<std::string> files;
      for (const auto& m : mocap) {
        if (g_file_test(m.c_str(), G_FILE_TEST_IS_DIR)) {
          GDir* dir = g_dir_open(m.c_str(), 0, nullptr);
          std::vector<std::string> names;
          while (const gchar* n = dir ? g_dir_read_name(dir) : nullptr)
            if (g_str_has_suffix(n, ".bvh")) names.push_back(m + "/" + n);
          if (dir) g_dir_close(dir);
          std::sort(names.begin(), names.end());
          files.insert(files.end(), names.begin(), names.end());
        } else {
          files.push_back(m);
        }
      }
      if (files.empty()) throw at::InputError(mocap.front(), 0, "no BVH files to learn from");
      OutputFile file(out, files);  // refused now if it is an input or cannot be written
      at::PoseFitter fitter(m, values);
      at::RetargetOptions ro;
      ro.targetBranches = true;
      std::vector<Eigen::VectorXd> samples;
      for (const auto& f : files) {
        const at::SkeletonSequence seq = at::readMotionFile(f);
        at::Retargeter r(fitter.restSkeleton(), ro);
        fitter.reset();
        for (std::size_t k = 0; k < seq.frames.size(); ++k) {
          const at::PoseFit fit = fitter.fit(r.process(seq.frames[k], 1.0 / seq.fps));
          if (k % step) continue;
          Eigen::VectorXd body(at::PosePrior::kDims);
          for (int j = 1; j < at::kBodyJoints; ++j) body.segment<3>(3 * (j - 1)) = fit.pose[j];
          samples.push_back(body);
        }
      }
      Eigen::MatrixXd data(static_cast<Eigen::Index>(samples.size()), at::PosePrior::kDims);
      for (std::size_t i = 0; i < samples.size(); ++i) data.row(i) = samples[i].transpose();
      try {
        at::savePosePrior(at::learnPosePrior(data, 8), file.writePath());
      } catch (const at::InputError&) {
        throw at::InputError(out, 0, "cannot write the file");
      }
      file.commit();
      std::printf("wrote %s: 8 components from %zu poses of %zu files\n", out.c_str(), samples.size(), files.size());
      return 0;
    }
    if (sub == "info") {
      std::printf("%s (%s)\n  %d skin vertices (+%ld joint anchors), %zu triangles, %zu UV vertices\n", model.c_str(),
                  m.name.c_str(), m.skinVertices, static_cast<long>(m.templateVertices.rows()) - m.skinVertices,
                  m.triangles.size(), m.uvs.size());
      std::printf("  %zu shape directions%s\n  shape parameters:\n", m.shapeDirections.size(),
                  m.poseDirections.size() ? ", pose blend shapes" : "");
      for (const auto& p : m.shapeParameters)
        std::printf("    %-12s %g..%g (default %.4g)  %s\n", p.name.c_str(), p.minimum, p.maximum, p.fallback, p.description.c_str());
      const at::JointLayout& smpl = at::jointLayout("smpl-24");
      std::printf("  joints (rest, metres):\n");
      for (int j = 0; j < at::kBodyJoints; ++j)
        std::printf("    %2d %-15s parent %2d  %8.4f %8.4f %8.4f\n", j, smpl.joints[j].c_str(), m.parents[j], rest[j].x(),
                    rest[j].y(), rest[j].z());
      return 0;
    }
    if (sub == "export") {
      if (out.empty()) usageError("export needs -o MESH.obj", kModelUsage);
      std::vector<at::PoseFrame> frames(1);
      if (!pose.empty()) {
        frames = at::readPoseJson(pose);
        if (frame >= 0) {
          if (frame >= static_cast<int>(frames.size()))
            throw at::InputError(pose, 0, "frame " + std::to_string(frame) + " does not exist (" + std::to_string(frames.size()) + " frames)");
          frames = {frames[frame]};
        }
      }
      const bool sequence = frames.size() > 1;
      const bool png = g_str_has_suffix(out.c_str(), ".png");
      if (sequence && framePath(out, 0).empty())
        usageError("several frames need an output name with one %d or %04d (or give --frame N)", kModelUsage);
      for (std::size_t f = 0; f < frames.size(); ++f) {
        const at::PosedSkeleton posed = at::forwardKinematics(m, rest, frames[f].rotations, frames[f].translation);
        const at::Vertices v = at::skin(m, shaped, rest, posed, frames[f].rotations);
        const std::string name = sequence ? framePath(out, static_cast<int>(f)) : out;
        if (png) {
          writeImageFile(name, at::drawBodyViews(m, v), {model, pose});
        } else {
          OutputFile file(name, {model, pose});
          try {
            at::writeObj(file.writePath(), m, v, sequence ? "frame " + std::to_string(f) : "");
          } catch (const at::InputError&) {
            throw at::InputError(name, 0, "cannot write the file");
          }
          file.commit();
        }
        if (!sequence || f + 1 == frames.size())
          std::printf("wrote %s%s\n", name.c_str(), sequence ? (" (" + std::to_string(frames.size()) + " frames)").c_str() : "");
      }
      return 0;
    }
    usageError("unknown model command '" + sub + "'", kModelUsage);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actiontransfer: error: %s\n", e.what());
    return 1;
  }
}

int cmdLayouts() {
  for (const at::JointLayout* l : at::allJointLayouts()) {
    std::printf("%s (%d joints):", l->name.c_str(), l->size());
    for (int j = 0; j < l->size(); ++j)
      std::printf(" %s%s", l->joints[j].c_str(), l->parents[j] < 0 ? "[root]" : "");
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int cmdTarget(int argc, char** argv);  // cmd_target.cpp
const char* targetUsage();
int cmdTransfer(int argc, char** argv);  // cmd_transfer.cpp
const char* transferUsage();
int cmdEval(int argc, char** argv);  // cmd_eval.cpp
const char* evalUsage();
int cmdRefine(int argc, char** argv);  // cmd_refine.cpp
const char* refineUsage();
int cmdTrack(int argc, char** argv);  // cmd_track.cpp
const char* trackUsage();
int cmdBatch(int argc, char** argv);  // cmd_batch.cpp
const char* batchUsage();
int cmdLive(int argc, char** argv);  // cmd_live.cpp
const char* liveUsage();

// Usage mistakes exit 2, bad input 1, each with its message.
int runReportingErrors(int (*command)(int, char**), int argc, char** argv) {
  try {
    return command(argc, argv);
  } catch (const PipelineFailure& e) {
    endProgressLine();
    std::fprintf(stderr, "actiontransfer: error: %s\n", e.what());
    return 1;
  } catch (const std::invalid_argument& e) {
    endProgressLine();
    std::fprintf(stderr, "actiontransfer: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    endProgressLine();
    std::fprintf(stderr, "actiontransfer: %s\n", e.what());
    return 1;
  }
}

// A result that could not be printed (stdout on a full disk, /dev/full) is a failure too.
int flushed(int status) {
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::fprintf(stderr, "actiontransfer: error: cannot write the results to standard output (%s)\n", std::strerror(errno));
    return 1;
  }
  return status;
}

// --verbose, anywhere on the line: the libraries' own log lines too (OpenCV's warnings, GLib's
// and GStreamer's warnings and criticals). Without it, only the tool speaks; what those lines
// would signal, the tool says as an error naming the file.
bool takeVerbose(int& argc, char** argv) {
  bool verbose = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--verbose")) verbose = true;
    else argv[kept++] = argv[i];
  }
  argv[kept] = nullptr;
  argc = kept;
  return verbose;
}

// Warnings, criticals and messages go unsaid; an error (fatal: GLib aborts after it) is still said.
void quietLibraryLog(const gchar* domain, GLogLevelFlags level, const gchar* message, gpointer data) {
  if (level & (G_LOG_LEVEL_ERROR | G_LOG_FLAG_FATAL)) g_log_default_handler(domain, level, message, data);
}

int main(int argc, char** argv) {
  if (takeVerbose(argc, argv)) {
    g_setenv("OPENCV_LOG_LEVEL", "INFO", FALSE);  // the plugin leaves OpenCV's log on when it is set
  } else if (!g_getenv("GST_DEBUG") && !g_getenv("G_MESSAGES_DEBUG")) {
    g_log_set_default_handler(quietLibraryLog, nullptr);
    for (const char* domain : {"GStreamer", "GLib", "GLib-GObject", "GLib-GIO"})
      g_log_set_handler(domain, static_cast<GLogLevelFlags>(G_LOG_LEVEL_WARNING | G_LOG_LEVEL_CRITICAL | G_LOG_LEVEL_MESSAGE),
                        quietLibraryLog, nullptr);
  }
  if (argc < 2 || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "--help")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string cmd = argv[1];
  if (cmd == "help") {
    if (argc > 2 && std::string(argv[2]) == "retarget") std::fputs(kRetargetUsage, stdout);
    else if (argc > 2 && std::string(argv[2]) == "preview") std::fputs(kPreviewUsage, stdout);
    else if (argc > 2 && std::string(argv[2]) == "model") std::fputs(kModelUsage, stdout);
    else if (argc > 2 && std::string(argv[2]) == "target") std::fputs(targetUsage(), stdout);
    else if (argc > 2 && std::string(argv[2]) == "transfer") std::fputs(transferUsage(), stdout);
    else if (argc > 2 && std::string(argv[2]) == "eval") std::fputs(evalUsage(), stdout);
    else if (argc > 2 && std::string(argv[2]) == "refine") std::fputs(refineUsage(), stdout);
    else if (argc > 2 && std::string(argv[2]) == "track") std::fputs(trackUsage(), stdout);
    else if (argc > 2 && std::string(argv[2]) == "batch") std::fputs(batchUsage(), stdout);
    else if (argc > 2 && std::string(argv[2]) == "live") std::fputs(liveUsage(), stdout);
    else std::fputs(kUsage, stdout);
    return 0;
  }
  gst_init(nullptr, nullptr);
  actiontransfer_register_static();
  if (cmd == "retarget") return cmdRetarget(argc, argv);
  if (cmd == "layouts") return cmdLayouts();
  if (cmd == "info") return cmdInfo(argc, argv);
  if (cmd == "preview") return cmdPreview(argc, argv);
  if (cmd == "model") return cmdModel(argc, argv);
  if (cmd == "target") return flushed(runReportingErrors(cmdTarget, argc, argv));
  if (cmd == "transfer") return flushed(runReportingErrors(cmdTransfer, argc, argv));
  if (cmd == "eval") return flushed(runReportingErrors(cmdEval, argc, argv));
  if (cmd == "refine") return flushed(runReportingErrors(cmdRefine, argc, argv));
  if (cmd == "track") return flushed(runReportingErrors(cmdTrack, argc, argv));
  if (cmd == "batch") return flushed(runReportingErrors(cmdBatch, argc, argv));
  if (cmd == "live") return flushed(runReportingErrors(cmdLive, argc, argv));
  std::fprintf(stderr, "actiontransfer: unknown command '%s'\n\n%s", cmd.c_str(), kUsage);
  return 2;
}
