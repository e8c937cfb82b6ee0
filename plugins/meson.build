# The GStreamer plugin `actiontransfer`: thin elements around lib/.
plugin_sources = files(
  'skeletonstream.cpp',
  'rate_preference.cpp',
  'gstmotionparse.cpp',
  'gstmotionenc.cpp',
  'gstskelretarget.cpp',
  'bodyposestream.cpp',
  'gstsmplposegen.cpp',
  'gstsmplrender.cpp',
  'posemeta.cpp',
  'imagejointsmeta.cpp',
  'footcontactsmeta.cpp',
  'gstposeestimate.cpp',
  'gstskeletonoverlay.cpp',
  'gstuvtexturefuse.cpp',
  'plugin.cpp',
)
plugin_inc = include_directories('.')
plugin_static = static_library('gstactiontransfer_static', plugin_sources,
  dependencies : [actiontransfer_dep, gst_dep, gstbase_dep, gstvideo_dep],
  cpp_args : ['-DPACKAGE_VERSION="' + meson.project_version() + '"', '-DAT_DEFAULT_MODEL="' + default_model + '"',
              '-DAT_DEFAULT_PRIOR="' + default_prior + '"',
              '-DAT_DEFAULT_POSE_MODELS="' + default_pose_models + '"'],
  pic : true)
plugin_static_dep = declare_dependency(link_whole : plugin_static,
  include_directories : plugin_inc,
  dependencies : [actiontransfer_dep, gst_dep, gstbase_dep, gstvideo_dep])

plugins_install_dir = gst_dep.get_variable('pluginsdir')
gst_plugin = shared_module('gstactiontransfer', 'plugin_module.cpp',
  dependencies : plugin_static_dep,
  install : true,
  install_dir : plugins_install_dir)
