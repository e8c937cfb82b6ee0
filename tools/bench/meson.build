# Benchmarks find the built model, prior, pose models and the data as the CLI does (the
# ACTIONTRANSFER_* variables override them), from any working folder.
bench_args = ['-DAT_DEFAULT_MODEL="' + default_model + '"', '-DAT_DEFAULT_PRIOR="' + default_prior + '"',
              '-DAT_DEFAULT_POSE_MODELS="' + default_pose_models + '"', '-DAT_DEFAULT_DATA="' + data_dir + '"']
retarget_bench = executable('retarget_bench', 'retarget_bench.cpp', dependencies : plugin_static_dep, cpp_args : bench_args)
benchmark('retarget', retarget_bench, env : test_env_bench, timeout : 600)
body_bench = executable('body_bench', 'body_bench.cpp', dependencies : actiontransfer_dep, cpp_args : bench_args)
if have_body_model
  benchmark('body', body_bench, args : [default_model], depends : body_model, timeout : 600)
endif
fit_bench = executable('fit_bench', 'fit_bench.cpp', dependencies : actiontransfer_dep, cpp_args : bench_args)
if have_body_model
  benchmark('fit', fit_bench, args : [default_model, default_prior], env : test_env_bench, depends : [body_model, pose_prior],
            timeout : 600)
endif
render_bench = executable('render_bench', 'render_bench.cpp', dependencies : plugin_static_dep, cpp_args : bench_args)
if have_body_model
  benchmark('render', render_bench, env : test_env_bench, depends : [body_model, pose_prior], timeout : 1800)
endif
pose_bench = executable('pose_bench', 'pose_bench.cpp', dependencies : plugin_static_dep, cpp_args : bench_args)
if have_pose_models
  pose_bench_env = environment()
  pose_bench_env.set('ACTIONTRANSFER_DATA', data_dir)
  pose_bench_env.set('ACTIONTRANSFER_POSE_MODELS', default_pose_models)
  benchmark('pose', pose_bench, env : pose_bench_env, depends : pose_models, timeout : 900)
endif
target_bench = executable('target_bench', 'target_bench.cpp', dependencies : plugin_static_dep, cpp_args : bench_args)
if have_body_model and have_pose_models
  target_bench_env = environment()
  target_bench_env.set('ACTIONTRANSFER_DATA', data_dir)
  target_bench_env.set('ACTIONTRANSFER_MODEL', default_model)
  target_bench_env.set('ACTIONTRANSFER_PRIOR', default_prior)
  target_bench_env.set('ACTIONTRANSFER_POSE_MODELS', default_pose_models)
  benchmark('target', target_bench, env : target_bench_env, depends : [body_model, pose_prior, pose_models], timeout : 900)
endif
trajectory_bench = executable('trajectory_bench', 'trajectory_bench.cpp', dependencies : [plugin_static_dep, dependency('gstreamer-app-1.0')],
  cpp_args : bench_args)
if have_body_model and have_pose_models
  benchmark('trajectory', trajectory_bench, env : target_bench_env, depends : [body_model, pose_prior, pose_models], timeout : 1800)
endif
plate_bench = executable('plate_bench', 'plate_bench.cpp', dependencies : actiontransfer_dep, cpp_args : bench_args)
if have_pose_models
  benchmark('plate', plate_bench, env : pose_bench_env, depends : pose_models, timeout : 1800)
endif
mask_bench = executable('mask_bench', 'mask_bench.cpp', dependencies : actiontransfer_dep, cpp_args : bench_args)
if have_pose_models
  benchmark('mask', mask_bench, env : pose_bench_env, depends : pose_models, timeout : 1800)
endif
