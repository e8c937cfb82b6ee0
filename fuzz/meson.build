# libFuzzer targets, one per parser (jobs: the batch job list, from tools/). Built only with -Dfuzz=true and clang++ (scripts/fuzz).
if get_option('fuzz')
  foreach name : ['bvh', 'trc', 'json', 'body', 'render', 'exif', 'profile']
    executable('fuzz_' + name, 'fuzz_' + name + '.cpp',
      dependencies : actiontransfer_dep,
      cpp_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'])
  endforeach
  executable('fuzz_jobs', 'fuzz_jobs.cpp', '../tools/batch_jobs.cpp',
    include_directories : include_directories('../tools'),
    dependencies : [actiontransfer_dep, dependency('glib-2.0')],
    cpp_args : ['-fsanitize=fuzzer,address,undefined'],
    link_args : ['-fsanitize=fuzzer,address,undefined'])
endif
