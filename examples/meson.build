# Examples built and run by the tests: embedding the elements in a C application, and the same
# transfer from Python through PyGObject.
add_languages('c', native : false)
cc = meson.get_compiler('c')
skeletons_to_frames = executable('skeletons_to_frames', 'embed/skeletons_to_frames.c',
  include_directories : include_directories('../plugins'),
  dependencies : [gst_dep, dependency('gstreamer-app-1.0'), cc.find_library('m')])
photo_to_video = executable('photo_to_video', 'embed/photo_to_video.c', dependencies : [gst_dep])
example_env = environment()
example_env.set('GST_PLUGIN_PATH', meson.project_build_root() / 'plugins')
example_env.set('GST_REGISTRY_1_0', meson.project_build_root() / 'examples' / 'registry.bin')
example_env.set('ACTIONTRANSFER_MODEL', default_model)
example_env.set('ACTIONTRANSFER_PRIOR', default_prior)
example_env.set('ACTIONTRANSFER_DATA', data_dir)
example_env.set('ACTIONTRANSFER_POSE_MODELS', default_pose_models)
test('example_embed', find_program('embed/test_embed.sh'), args : [skeletons_to_frames.full_path(), meson.current_build_dir()],
  env : example_env, depends : [skeletons_to_frames, gst_plugin, body_model, pose_prior], timeout : 300)
# Photos and a CMU walk -> a target profile and a video of the target walking, with the C API and
# from Python (/usr/bin/python3: Debian's python3-gi), and their errors on bad input.
test('example_transfer', find_program('test_transfer.sh'),
  args : [meson.current_build_dir() / 'transfer', 'mp4', '2', photo_to_video.full_path()],
  env : example_env, depends : [photo_to_video, gst_plugin, body_model, pose_prior, pose_models], timeout : 300)
test('example_python', find_program('test_transfer.sh'),
  args : [meson.current_build_dir() / 'python', 'webm', '1', '/usr/bin/python3', meson.current_source_dir() / 'python' / 'transfer.py'],
  env : example_env, depends : [gst_plugin, body_model, pose_prior, pose_models], timeout : 300)
