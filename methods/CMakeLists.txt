# methods: the method registry (named configurations of the engine), DeepDeblurRF's alternation
# hooks and the run orchestration of `wsnerf train` / `wsnerf render` (run directory,
# results.json).
wsnerf_folder_requires(methods wsnerf_ws_nerf wsnerf_networks wsnerf_engine wsnerf_datasets
  wsnerf_metrics)
wsnerf_library(wsnerf_methods
  SOURCES method_registry.cc run_method.cc guided_methods.cc deepdeblurrf_hooks.cc
  DEPS wsnerf_ws_nerf wsnerf_networks wsnerf_engine wsnerf_datasets wsnerf_metrics wsnerf_core)

wsnerf_test(wsnerf_methods_test
  SOURCES run_method_test.cc deepdeblurrf_hooks_test.cc
  DEPS wsnerf_methods wsnerf_trainer_testing
  LABELS unit)

# Tiny end-to-end training runs (nerf and bad-nerf on an analytic scene, results.json, render).
wsnerf_test(wsnerf_methods_e2e_test
  SOURCES methods_e2e_test.cc
  DEPS wsnerf_methods wsnerf_trainer_testing
  LABELS e2e
  TIMEOUT 600)

# deepdeblurrf and WS-NeRF (+ ablations) end to end on a tiny generated scene (a few minutes).
wsnerf_test(wsnerf_guided_methods_e2e_test
  SOURCES guided_methods_e2e_test.cc
  DEPS wsnerf_methods
  LABELS e2e
  TIMEOUT 1200)

# Quality check on the quick preset's motion scenes (minutes per method): `slow` label, not CI.
#   ctest --test-dir build -L slow -R Quality --output-on-failure
wsnerf_test(wsnerf_methods_quality_test
  SOURCES methods_quality_test.cc
  DEPS wsnerf_methods
  LABELS slow
  TIMEOUT 7200
  RUNS_WSNERF)

# Peak memory flat over steps (issue 27): sharp-oracle in CI, every native method under `slow`.
wsnerf_test(wsnerf_peak_memory_test
  SOURCES peak_memory_test.cc
  DEPS wsnerf_core
  LABELS e2e
  TIMEOUT 600
  RUNS_WSNERF)
wsnerf_test(wsnerf_peak_memory_slow_test
  SOURCES peak_memory_slow_test.cc
  DEPS wsnerf_core
  LABELS slow
  TIMEOUT 3600
  RUNS_WSNERF)
