project('actiontransfer', 'cpp',
  version : '0.1.0',
  license : 'MIT',
  meson_version : '>= 1.0',
  default_options : ['cpp_std=c++17', 'warning_level=2', 'buildtype=release', 'b_ndebug=if-release'])

cxx = meson.get_compiler('cpp')
eigen_dep = dependency('eigen3')
json_dep = dependency('nlohmann_json')

# Real test data lives outside the repository (../shared/data next to a checkout; see README).
data_dir = get_option('data_dir')
if data_dir == ''
  data_dir = meson.project_source_root() / '..' / 'shared' / 'data'
endif

# The body model the build makes from the MakeHuman assets (tools/meson.build); elements and
# tools look for it here unless ACTIONTRANSFER_MODEL or a property says otherwise.
default_model = meson.project_build_root() / 'tools' / 'makehuman.atbm'
default_prior = meson.project_build_root() / 'tools' / 'pose_prior.json'
# The converted pose models (tools/models/meson.build); ACTIONTRANSFER_POSE_MODELS or a property
# may point elsewhere.
default_pose_models = meson.project_build_root() / 'tools' / 'models'

subdir('lib')
if not get_option('fuzz')
  gst_dep = dependency('gstreamer-1.0', version : '>= 1.20')
  gstbase_dep = dependency('gstreamer-base-1.0', version : '>= 1.20')
  gstvideo_dep = dependency('gstreamer-video-1.0', version : '>= 1.20')
  subdir('plugins')
  subdir('tools')
  subdir('tests')
  subdir('pipelines')
  subdir('examples')
endif
subdir('fuzz')
