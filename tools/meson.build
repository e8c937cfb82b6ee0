actiontransfer_exe = executable('actiontransfer', 'actiontransfer.cpp',
  dependencies : plugin_static_dep,
  install : true)
test_env_bench = environment()
test_env_bench.set('ACTIONTRANSFER_DATA', data_dir)
subdir('bench')
