actiontransfer_exe = executable('actiontransfer', 'actiontransfer.cpp',
  dependencies : plugin_static_dep,
  install : true)
subdir('bench')
