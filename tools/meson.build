# The body model the build makes (and installs); `actiontransfer model` and the tests use it.
makehuman_dir = get_option('makehuman_dir')
if makehuman_dir == ''
  makehuman_dir = data_dir / 'makehuman' / 'makehuman' / 'data'
endif

actiontransfer_exe = executable('actiontransfer', 'actiontransfer.cpp', 'cli.cpp', 'cmd_target.cpp', 'cmd_transfer.cpp', 'cmd_eval.cpp', 'cmd_refine.cpp', 'cmd_track.cpp', 'cmd_batch.cpp', 'batch_jobs.cpp', 'cmd_live.cpp', 'pipeline_watch.cpp',
  dependencies : [plugin_static_dep, dependency('gstreamer-app-1.0'), dependency('gstreamer-pbutils-1.0')],
  cpp_args : ['-DAT_DEFAULT_MODEL="' + default_model + '"', '-DAT_DEFAULT_PRIOR="' + default_prior + '"',
              '-DAT_DEFAULT_POSE_MODELS="' + default_pose_models + '"'],
  install : true)

# The README's picture of a result (scripts/demo makes it): photos, motion and output frames.
contact_sheet_exe = executable('contact_sheet', 'contact_sheet.cpp', dependencies : opencv_dep)

fs = import('fs')
have_body_model = fs.is_dir(makehuman_dir)
if have_body_model
  body_model = custom_target('makehuman-model',
    output : 'makehuman.atbm',
    command : [actiontransfer_exe, 'model', 'build', '--makehuman', makehuman_dir, '-o', '@OUTPUT@'],
    build_by_default : true,
    install : true,
    install_dir : get_option('datadir') / 'actiontransfer')
  mocap_dir = data_dir / 'mocap' / 'cmu'
endif
if have_body_model and fs.is_dir(mocap_dir)
  pose_prior = custom_target('pose-prior',
    output : 'pose_prior.json',
    command : [actiontransfer_exe, 'model', 'prior', '--model', body_model, '--mocap', mocap_dir, '-o', '@OUTPUT@'],
    build_by_default : true,
    install : true,
    install_dir : get_option('datadir') / 'actiontransfer')
else
  pose_prior = []
endif
if not have_body_model
  warning('MakeHuman assets not found at ' + makehuman_dir + ': no body model is built (set -Dmakehuman_dir)')
  body_model = []
endif

subdir('models')

test_env_bench = environment()
test_env_bench.set('ACTIONTRANSFER_DATA', data_dir)
subdir('bench')
