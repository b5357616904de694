# ws_nerf/: the WS-NeRF controller (SPEC 6): the physical observer stream, observer MLP, heads,
# experts, texture mask and guide (controller_parts), the Mamba block and gated temporal memory,
# damping, and the world-state controller that runs them as trainer hooks (observer, memory,
# heads, reward, pseudo-supervised update, compound loss).
wsnerf_library(wsnerf_ws_nerf
  SOURCES controller_parts.cc damping.cc mamba.cc temporal_memory.cc ws_nerf_controller.cc
  DEPS wsnerf_networks wsnerf_metrics wsnerf_engine wsnerf_core wsnerf_torch)

wsnerf_test(wsnerf_ws_nerf_test
  SOURCES controller_parts_test.cc damping_test.cc mamba_test.cc temporal_memory_test.cc
          ws_nerf_controller_test.cc
  DEPS wsnerf_ws_nerf wsnerf_trainer_testing
  LABELS unit)
