# Examples built and run by the tests: embedding the elements in a C application.
add_languages('c', native : false)
cc = meson.get_compiler('c')
skeletons_to_frames = executable('skeletons_to_frames', 'embed/skeletons_to_frames.c',
  include_directories : include_directories('../plugins'),
  dependencies : [gst_dep, dependency('gstreamer-app-1.0'), cc.find_library('m')])
example_env = environment()
example_env.set('GST_PLUGIN_PATH', meson.project_build_root() / 'plugins')
example_env.set('GST_REGISTRY_1_0', meson.project_build_root() / 'examples' / 'registry.bin')
example_env.set('ACTIONTRANSFER_MODEL', default_model)
example_env.set('ACTIONTRANSFER_PRIOR', default_prior)
test('example_embed', find_program('embed/test_embed.sh'), args : [skeletons_to_frames.full_path(), meson.current_build_dir()],
  env : example_env, depends : [skeletons_to_frames, gst_plugin, body_model, pose_prior], timeout : 300)
