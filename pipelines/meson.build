# CI runs every gst-launch line in this folder (run.sh checks the outputs' frame counts).
pipelines_env = environment()
pipelines_env.set('ACTIONTRANSFER_DATA', data_dir)
test('pipelines', find_program('run.sh'),
  args : [meson.project_build_root()],
  env : pipelines_env,
  depends : [gst_plugin, actiontransfer_exe, body_model, pose_prior, pose_models],
  timeout : 1500)
