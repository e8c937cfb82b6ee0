# libactiontransfer: all algorithms, plain C++ (Eigen, std), no GLib or GStreamer types.
lib_sources = files(
  'skeleton/landmark.cpp',
  'skeleton/layout.cpp',
  'skeleton/skeleton.cpp',
  'skeleton/bones.cpp',
  'skeleton/foot_contact.cpp',
  'skeleton/retarget.cpp',
  'skeleton/trajectory.cpp',
  'motion/text_lines.cpp',
  'common/camera.cpp',
  'common/text.cpp',
  'common/image_file.cpp',
  'motion/bvh.cpp',
  'motion/bvh_mapping.cpp',
  'motion/json_skeleton.cpp',
  'motion/motion_stream.cpp',
  'render/skeleton_sheet.cpp',
  'render/mesh_sheet.cpp',
  'render/atlas.cpp',
  'render/body_framing.cpp',
  'render/gl_context.cpp',
  'render/gl_context_egl.cpp',
  'render/gl_context_osmesa.cpp',
  'render/mesh_renderer.cpp',
  'render/yuv420.cpp',
  'body/body_model.cpp',
  'body/makehuman.cpp',
  'body/model_file.cpp',
  'body/obj_export.cpp',
  'body/npz.cpp',
  'body/smpl_npz.cpp',
  'fit/pose_fitter.cpp',
  'fit/pose_prior.cpp',
  'fit/view_fit.cpp',
  'fit/shape_fit.cpp',
  'fit/surface_offsets.cpp',
  'fit/silhouette_match.cpp',
  'fit/silhouette_pose.cpp',
  'perception/blazepose.cpp',
  'perception/left_right.cpp',
  'perception/monocular_trajectory.cpp',
  'perception/people_tracker.cpp',
  'perception/person_segmenter.cpp',
  'perception/person_matter.cpp',
  'perception/pose_skeleton.cpp',
  'render/pose_overlay.cpp',
  'texture/uv_texture.cpp',
  'target/calibration.cpp',
  'target/target_profile.cpp',
  'target/target_builder.cpp',
  'target/plate.cpp',
  'target/patch_inpaint.cpp',
  'target/learned_inpaint.cpp',
  'target/keyframes.cpp',
  'target/photo_exif.cpp',
  'eval/image_metrics.cpp',
)
libzip_dep = dependency('libzip')
opencv_dep = dependency('opencv4')  # core, imgproc, imgcodecs, dnn, ml
# OpenGL through EGL (Mesa surfaceless/device) or OSMesa; entry points come from each driver.
egl_dep = dependency('egl')
osmesa_dep = dependency('osmesa')
toml_dep = dependency('tomlplusplus')  # camera calibration files
exif_dep = dependency('libexif')  # photos' focal lengths
lib_inc = include_directories('.')
# The depthwise and pointwise layers without fused multiply-adds: their vectorised loops and their
# scalar ends (and the AVX-512, AVX2 and baseline builds of them) then round alike, so a value does
# not depend on which of them computed it, nor on the processor.
depthwise_lib = static_library('depthwise', 'perception/depthwise_convolution.cpp', 'perception/pointwise_convolution.cpp',
  include_directories : lib_inc,
  dependencies : [opencv_dep],
  cpp_args : ['-ffp-contract=off'],
  pic : true)
actiontransfer_lib = static_library('actiontransfer', lib_sources,
  include_directories : lib_inc,
  dependencies : [eigen_dep, json_dep, opencv_dep, libzip_dep, egl_dep, osmesa_dep, toml_dep, exif_dep],
  link_whole : depthwise_lib,
  pic : true)
actiontransfer_dep = declare_dependency(link_with : actiontransfer_lib,
  include_directories : lib_inc,
  dependencies : [eigen_dep, opencv_dep, exif_dep])
