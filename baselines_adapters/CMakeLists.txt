# External methods' official code (SPEC section 1): per method a spec <method>.json, exporters of
# our scenes into their layouts, and the export -> run -> import job (`wsnerf adapter`, matrix
# entries external:<method>). Uses datasets (scene readers/writers) and metrics (evaluation).
wsnerf_library(wsnerf_baselines_adapters
  SOURCES adapter.cc adapter_spec.cc layouts.cc
  DEPS wsnerf_core wsnerf_datasets wsnerf_metrics)
# Spec files are read from the source tree unless $WSNERF_ADAPTERS or --specs names another folder.
target_compile_definitions(wsnerf_baselines_adapters PRIVATE
    WSNERF_ADAPTERS_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

wsnerf_test(wsnerf_baselines_adapters_test
  SOURCES adapters_test.cc
  DEPS wsnerf_baselines_adapters
  LABELS unit)

# The stand-in external method through `wsnerf adapter` and `wsnerf bench` (python3 needed).
wsnerf_test(wsnerf_baselines_adapters_e2e_test
  SOURCES adapters_e2e_test.cc
  DEPS wsnerf_core
  LABELS e2e
  TIMEOUT 300
  RUNS_WSNERF)

# cpu_shim.py's checks before it runs anything (python3 only).
wsnerf_test(wsnerf_cpu_shim_test
  SOURCES cpu_shim_test.cc
  DEPS wsnerf_core
  LABELS e2e)

# The official Deblur-NeRF and BAD-NeRF programs through the shim and the adapter (label
# external: Debian's python3-torch, the repositories in $WSNERF_REPO_<NAME>, minutes of CPU).
wsnerf_test(wsnerf_official_code_external_test
  SOURCES official_code_external_test.cc
  DEPS wsnerf_core
  LABELS external
  TIMEOUT 3600
  RUNS_WSNERF)
