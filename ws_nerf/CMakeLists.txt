# ws_nerf: the radiance-field engine (SPEC 5). The kernel/field sources (hash encoding, SH,
# contraction, occupancy grid, ray marching, compositing, renderer) are owned by the kernels
# part; the trainer part appends to WSNERF_WS_NERF_TRAINER_SOURCES / _TRAINER_DEPS in the
# marked block below.
set(WSNERF_WS_NERF_KERNEL_SOURCES
  hash_encoding.cc sh_encoding.cc contraction.cc field.cc occupancy_grid.cc ray_marching.cc
  sample_pruning.cc compositing.cc renderer.cc)
set(WSNERF_WS_NERF_TRAINER_SOURCES)
set(WSNERF_WS_NERF_TRAINER_TESTS)
set(WSNERF_WS_NERF_TRAINER_DEPS)

# --- trainer sources ---
list(APPEND WSNERF_WS_NERF_TRAINER_SOURCES
  patch_sampler.cc camera_trajectory.cc blur_formation.cc train_options.cc checkpoint.cc
  telemetry.cc trainer.cc)
wsnerf_library(wsnerf_ws_nerf_testing SOURCES trainer_test_scene.cc DEPS wsnerf_ws_nerf)
wsnerf_test(wsnerf_trainer_test
  SOURCES patch_sampler_test.cc camera_trajectory_test.cc blur_formation_test.cc
          trainer_test.cc
  DEPS wsnerf_ws_nerf wsnerf_ws_nerf_testing
  LABELS unit)
wsnerf_benchmark(wsnerf_trainer_bench SOURCES trainer_bench.cc
  DEPS wsnerf_ws_nerf wsnerf_ws_nerf_testing)
# --- end trainer sources ---

# The kernels/field part is its own library so that its tests build independently of the
# trainer part; wsnerf_ws_nerf (what other folders link) carries both.
wsnerf_library(wsnerf_ws_nerf_kernels
  SOURCES ${WSNERF_WS_NERF_KERNEL_SOURCES}
  DEPS wsnerf_core wsnerf_torch)
if(WSNERF_WS_NERF_TRAINER_SOURCES)
  wsnerf_library(wsnerf_ws_nerf
    SOURCES ${WSNERF_WS_NERF_TRAINER_SOURCES}
    DEPS wsnerf_ws_nerf_kernels wsnerf_core wsnerf_torch ${WSNERF_WS_NERF_TRAINER_DEPS})
else()
  add_library(wsnerf_ws_nerf INTERFACE)
  target_link_libraries(wsnerf_ws_nerf INTERFACE wsnerf_ws_nerf_kernels)
endif()

# Kernel/field tests (fast: parity, gradcheck, determinism, a tiny fit) and benchmarks.
wsnerf_test(wsnerf_ws_nerf_kernels_test
  SOURCES hash_encoding_test.cc sh_encoding_test.cc contraction_test.cc compositing_test.cc
          ray_marching_test.cc sample_pruning_test.cc field_test.cc renderer_test.cc
  DEPS wsnerf_ws_nerf_kernels
  LABELS unit)
wsnerf_benchmark(wsnerf_ws_nerf_bench SOURCES kernels_bench.cc DEPS wsnerf_ws_nerf_kernels)
