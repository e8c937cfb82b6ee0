gtest_dep = dependency('gtest', main : true)
gtest_nomain_dep = dependency('gtest', main : false)
gstcheck_dep = dependency('gstreamer-check-1.0')

test_env = environment()
test_env.set('ACTIONTRANSFER_DATA', data_dir)
# The tests register the plugin in-process; a private registry keeps them off the user's plugins.
test_env.set('GST_REGISTRY_1_0', meson.project_build_root() / 'tests' / 'registry.bin')

lib_tests = {
  'layouts' : 'test_layouts.cpp',
  'bvh' : 'test_bvh.cpp',
  'trc_json' : 'test_trc_json.cpp',
  'retarget' : 'test_retarget.cpp',
  'target' : 'test_target.cpp',
  'eval' : 'test_eval.cpp',
}
test_env.set('ACTIONTRANSFER_MODEL', default_model)
test_env.set('ACTIONTRANSFER_PRIOR', default_prior)
body_exe = executable('test_body', 'test_body.cpp', dependencies : [actiontransfer_dep, gtest_dep, json_dep])
test('body', body_exe, env : test_env, depends : body_model, timeout : 300)
render_exe = executable('test_render', 'test_render.cpp', dependencies : [actiontransfer_dep, gtest_dep])
test('render', render_exe, env : test_env, depends : body_model, timeout : 300)
test_env.set('ACTIONTRANSFER_POSE_MODELS', default_pose_models)
convolution_exe = executable('test_convolution_layers', 'test_convolution_layers.cpp', dependencies : [actiontransfer_dep, gtest_dep])
test('convolution_layers', convolution_exe, env : test_env, depends : pose_models, timeout : 120)
perception_exe = executable('test_perception', 'test_perception.cpp', dependencies : [actiontransfer_dep, gtest_dep, json_dep])
test('perception', perception_exe, env : test_env, depends : pose_models, timeout : 300)
texture_exe = executable('test_texture', 'test_texture.cpp', dependencies : [actiontransfer_dep, gtest_dep])
test('texture', texture_exe, env : test_env, depends : body_model, timeout : 300)
view_fit_exe = executable('test_view_fit', 'test_view_fit.cpp', dependencies : [actiontransfer_dep, gtest_dep])
test('view_fit', view_fit_exe, env : test_env, depends : [body_model, pose_prior, pose_models], timeout : 300)
fit_exe = executable('test_fit', 'test_fit.cpp', dependencies : [actiontransfer_dep, gtest_dep])
test('fit', fit_exe, env : test_env, depends : [body_model, pose_prior], timeout : 300)

foreach name, src : lib_tests
  exe = executable('test_' + name, src, dependencies : [actiontransfer_dep, gtest_dep])
  test(name, exe, env : test_env, timeout : 300)
endforeach

elements_exe = executable('test_elements', 'test_elements.cpp',
  dependencies : [plugin_static_dep, gtest_nomain_dep, gstcheck_dep, json_dep])
test('elements', elements_exe, env : test_env, depends : [body_model, pose_prior], timeout : 300)

smplrender_exe = executable('test_smplrender', 'test_smplrender.cpp',
  dependencies : [plugin_static_dep, gtest_nomain_dep, gstcheck_dep])
test('smplrender', smplrender_exe, env : test_env, depends : [body_model, pose_prior], timeout : 300)

poseestimate_exe = executable('test_poseestimate', 'test_poseestimate.cpp',
  dependencies : [plugin_static_dep, gtest_nomain_dep, gstcheck_dep, json_dep])
test('poseestimate', poseestimate_exe, env : test_env, depends : pose_models, timeout : 900)
video_trajectory_exe = executable('test_video_trajectory', 'test_video_trajectory.cpp',
  dependencies : [plugin_static_dep, gtest_nomain_dep, gstcheck_dep, json_dep, dependency('gstreamer-app-1.0')])
test('video_trajectory', video_trajectory_exe, env : test_env, depends : pose_models, timeout : 1800)

video_fit_exe = executable('test_video_fit', 'test_video_fit.cpp',
  dependencies : [plugin_static_dep, gtest_nomain_dep, json_dep, dependency('gstreamer-app-1.0')],
  cpp_args : ['-DACTIONTRANSFER_EXE="' + actiontransfer_exe.full_path() + '"'])
test('video_fit', video_fit_exe, env : test_env, depends : [actiontransfer_exe, body_model, pose_prior, pose_models],
  timeout : 900)

batch_exe = executable('test_batch', 'test_batch.cpp',
  dependencies : [actiontransfer_dep, gtest_dep, json_dep],
  cpp_args : ['-DACTIONTRANSFER_EXE="' + actiontransfer_exe.full_path() + '"',
              '-DAT_SOURCE_DIR="' + meson.project_source_root() + '"'])
test('batch', batch_exe, env : test_env, depends : [actiontransfer_exe, body_model, pose_prior, pose_models], timeout : 600)

live_exe = executable('test_live', 'test_live.cpp',
  dependencies : [actiontransfer_dep, gtest_dep, json_dep],
  cpp_args : ['-DACTIONTRANSFER_EXE="' + actiontransfer_exe.full_path() + '"'])
# Alone: its latency and rate are what a user would see, not what another test's load leaves.
test('live', live_exe, env : test_env, depends : [actiontransfer_exe, body_model, pose_prior, pose_models],
  timeout : 600, is_parallel : false)

cli_exe = executable('test_cli', 'test_cli.cpp',
  dependencies : [actiontransfer_dep, gtest_dep],
  cpp_args : ['-DACTIONTRANSFER_EXE="' + actiontransfer_exe.full_path() + '"'])
test('cli', cli_exe, env : test_env, depends : [actiontransfer_exe, body_model, pose_prior, pose_models], timeout : 600)

uvtexturefuse_exe = executable('test_uvtexturefuse', 'test_uvtexturefuse.cpp',
  dependencies : [plugin_static_dep, gtest_nomain_dep, gstcheck_dep])
test('uvtexturefuse', uvtexturefuse_exe, env : test_env, depends : [body_model, pose_prior, pose_models], timeout : 300)

# Every Debian package the project uses is in scripts/setup's PACKAGES (elements, decoders of the
# test media, the built files' libraries), and the check itself catches one that is not.
packages_env = environment()
packages_env.set('ACTIONTRANSFER_DATA', data_dir)
test('packages', find_program('../scripts/check-packages'), args : [meson.project_build_root()], env : packages_env,
  depends : [actiontransfer_exe, gst_plugin, cli_exe], timeout : 300, priority : -10)
test('check_packages', find_program('test_check_packages.sh'), args : [meson.project_build_root()], env : packages_env,
  depends : [actiontransfer_exe, gst_plugin], timeout : 300)

cli_bad_input_exe = executable('test_cli_bad_input', 'test_cli_bad_input.cpp',
  dependencies : [gtest_dep],
  cpp_args : ['-DACTIONTRANSFER_EXE="' + actiontransfer_exe.full_path() + '"'])
test('cli_bad_input', cli_bad_input_exe, env : test_env, depends : [actiontransfer_exe, body_model, pose_prior, pose_models],
  timeout : 300)

one_shot_exe = executable('test_one_shot', 'test_one_shot.cpp',
  dependencies : [plugin_static_dep, gtest_dep],
  cpp_args : ['-DACTIONTRANSFER_EXE="' + actiontransfer_exe.full_path() + '"'])
test('one_shot', one_shot_exe, env : test_env, depends : [actiontransfer_exe, body_model, pose_prior, pose_models], timeout : 300)

# docs/elements.md is generated from the built plugin by scripts/elements-doc (pads, caps,
# properties with ranges and defaults, a launch line per element); this fails when the file and
# the built elements disagree, or an element has no launch line or one that sets a property it
# lacks. Fix: scripts/elements-doc build > docs/elements.md
test('elements_doc', find_program('../scripts/elements-doc'),
  args : [meson.project_build_root(), '--check', meson.project_source_root() / 'docs' / 'elements.md'],
  depends : gst_plugin, suite : 'docs', timeout : 120)
