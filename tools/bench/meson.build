retarget_bench = executable('retarget_bench', 'retarget_bench.cpp', dependencies : plugin_static_dep)
benchmark('retarget', retarget_bench, env : test_env_bench, timeout : 600)
