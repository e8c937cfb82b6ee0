# libFuzzer targets, one per parser. Built only with -Dfuzz=true and clang++ (scripts/fuzz).
if get_option('fuzz')
  foreach name : ['bvh', 'trc', 'json', 'body', 'render', 'exif']
    executable('fuzz_' + name, 'fuzz_' + name + '.cpp',
      dependencies : actiontransfer_dep,
      cpp_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'])
  endforeach
endif
