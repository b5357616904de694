# methods: the method registry (named configurations of the ws_nerf engine), training presets
# and the run orchestration of `wsnerf train` / `wsnerf render` (run directory, results.json).
if(NOT TARGET wsnerf_ws_nerf_testing OR NOT TARGET wsnerf_datasets OR NOT TARGET wsnerf_metrics)
  message(STATUS "methods: skipped until the ws_nerf trainer, datasets and metrics are built")
  return()
endif()
set(WSNERF_METHODS_SOURCES method_registry.cc presets.cc run_method.cc)
if(TARGET wsnerf_controller)
  list(APPEND WSNERF_METHODS_SOURCES guided_methods.cc)
endif()
wsnerf_library(wsnerf_methods
  SOURCES ${WSNERF_METHODS_SOURCES}
  DEPS wsnerf_ws_nerf wsnerf_datasets wsnerf_metrics wsnerf_core)
if(TARGET wsnerf_controller)
  # deepdeblurrf and ws-nerf (+ ablations) join the registry with the controller library.
  target_link_libraries(wsnerf_methods PUBLIC wsnerf_controller)
  target_compile_definitions(wsnerf_methods PRIVATE WSNERF_HAVE_CONTROLLER)
endif()

wsnerf_test(wsnerf_methods_test
  SOURCES run_method_test.cc
  DEPS wsnerf_methods wsnerf_ws_nerf_testing
  LABELS unit)

# Tiny end-to-end training runs (nerf and bad-nerf on an analytic scene, results.json, render).
wsnerf_test(wsnerf_methods_e2e_test
  SOURCES methods_e2e_test.cc
  DEPS wsnerf_methods wsnerf_ws_nerf_testing
  LABELS e2e
  TIMEOUT 600)

# deepdeblurrf and WS-NeRF (+ ablations) end to end on a tiny generated scene (a few minutes).
if(TARGET wsnerf_controller)
  wsnerf_test(wsnerf_guided_methods_e2e_test
    SOURCES guided_methods_e2e_test.cc
    DEPS wsnerf_methods
    LABELS e2e
    TIMEOUT 1200)
endif()

# Quality check on the quick preset's motion scenes (minutes per method): `slow` label, not CI.
#   ctest --test-dir build -L slow -R Quality --output-on-failure
wsnerf_test(wsnerf_methods_quality_test
  SOURCES methods_quality_test.cc
  DEPS wsnerf_methods
  LABELS slow
  TIMEOUT 7200)
if(TARGET wsnerf_methods_quality_test)
  target_compile_definitions(wsnerf_methods_quality_test PRIVATE WSNERF_EXE="$<TARGET_FILE:wsnerf>")
  add_dependencies(wsnerf_methods_quality_test wsnerf)
endif()
