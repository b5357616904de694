# ws_nerf: the radiance-field engine (SPEC 5). The kernel/field sources (hash encoding, SH,
# contraction, occupancy grid, ray marching, compositing, renderer) are owned by the kernels
# part; the trainer part appends to WSNERF_WS_NERF_TRAINER_SOURCES / _TRAINER_DEPS in the
# marked block below.
set(WSNERF_WS_NERF_KERNEL_SOURCES
  hash_encoding.cc sh_encoding.cc contraction.cc mixed_precision.cc field.cc occupancy_grid.cc
  ray_marching.cc sample_pruning.cc compositing.cc renderer.cc)
set(WSNERF_WS_NERF_TRAINER_SOURCES)
set(WSNERF_WS_NERF_TRAINER_TESTS)
set(WSNERF_WS_NERF_TRAINER_DEPS)

# --- trainer sources ---
list(APPEND WSNERF_WS_NERF_TRAINER_SOURCES
  patch_sampler.cc camera_trajectory.cc blur_formation.cc train_options.cc checkpoint.cc
  telemetry.cc trainer.cc deformable_kernel.cc)
wsnerf_library(wsnerf_ws_nerf_testing SOURCES trainer_test_scene.cc DEPS wsnerf_ws_nerf)
wsnerf_test(wsnerf_trainer_test
  SOURCES patch_sampler_test.cc camera_trajectory_test.cc blur_formation_test.cc
          trainer_test.cc deformable_kernel_test.cc
  DEPS wsnerf_ws_nerf wsnerf_ws_nerf_testing
  LABELS unit)
wsnerf_benchmark(wsnerf_trainer_bench SOURCES trainer_bench.cc
  DEPS wsnerf_ws_nerf wsnerf_ws_nerf_testing)
# --- end trainer sources ---


# --- networks and controller parts (SPEC 6) ---
# Each part is its own library with its own unit test so that it builds alone; a part joins the
# build once its first source file exists. Owners edit only their own wsnerf_ws_nerf_part() call.
function(wsnerf_ws_nerf_part name)
  cmake_parse_arguments(ARG "" "" "SOURCES;TESTS;DEPS" ${ARGN})
  list(GET ARG_SOURCES 0 first)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${first})
    return()
  endif()
  wsnerf_library(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS} wsnerf_core wsnerf_torch)
  if(ARG_TESTS)
    wsnerf_test(${name}_test SOURCES ${ARG_TESTS} DEPS ${name} LABELS unit)
  endif()
endfunction()

# NAFNet N0 / Ng (2D executors) and their training (`wsnerf train-deblur`).
wsnerf_ws_nerf_part(wsnerf_nafnet
  SOURCES nafnet.cc deblur_training.cc reward_model.cc
  TESTS nafnet_test.cc deblur_training_test.cc
  DEPS wsnerf_ws_nerf wsnerf_datasets wsnerf_metrics)
if(TARGET wsnerf_nafnet)
  # train-deblur end to end on generated tiny data: the tiny preset and the bootstrap render
  # input (~2-3 minutes on 2 cores).
  wsnerf_test(wsnerf_nafnet_e2e_test SOURCES deblur_training_e2e_test.cc DEPS wsnerf_nafnet
    LABELS e2e)
endif()
# DINOv2 ViT-S/14 (frozen semantic backbone of the observer).
wsnerf_ws_nerf_part(wsnerf_dinov2
  SOURCES dinov2.cc
  TESTS dinov2_test.cc)
# Mamba block and the gated temporal memory.
wsnerf_ws_nerf_part(wsnerf_mamba
  SOURCES mamba.cc temporal_memory.cc
  TESTS mamba_test.cc temporal_memory_test.cc)
# Controller parts: physical observer stream, observer MLP, heads, experts, texture mask, guide,
# damping, pseudo-targets and controller loss, differentiable SSIM.
# wsnerf_metrics: the SSIM loss test compares with the evaluation SSIM (and brings OpenCV for
# the low-pass test).
wsnerf_ws_nerf_part(wsnerf_controller_parts
  SOURCES controller_parts.cc damping.cc ssim_loss.cc
  TESTS controller_parts_test.cc damping_test.cc ssim_loss_test.cc
  DEPS wsnerf_metrics)
# Guided methods as trainer hooks: the 2D estimates D and DeepDeblurRF's alternation, and the
# WS-NeRF world-state controller (observer, memory, heads, reward, damping, compound loss).
if(TARGET wsnerf_nafnet AND TARGET wsnerf_controller_parts)
  set(WSNERF_CONTROLLER_SOURCES guide_targets.cc deepdeblurrf_hooks.cc)
  set(WSNERF_CONTROLLER_DEPS wsnerf_nafnet wsnerf_controller_parts wsnerf_ws_nerf wsnerf_metrics)
  if(TARGET wsnerf_dinov2 AND TARGET wsnerf_mamba AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ws_nerf_controller.cc)
    list(APPEND WSNERF_CONTROLLER_SOURCES ws_nerf_controller.cc)
    list(APPEND WSNERF_CONTROLLER_DEPS wsnerf_dinov2 wsnerf_mamba)
  endif()
  wsnerf_library(wsnerf_controller SOURCES ${WSNERF_CONTROLLER_SOURCES}
    DEPS ${WSNERF_CONTROLLER_DEPS} wsnerf_core wsnerf_torch)
  set(WSNERF_CONTROLLER_TESTS guide_targets_test.cc)
  if(ws_nerf_controller.cc IN_LIST WSNERF_CONTROLLER_SOURCES)
    list(APPEND WSNERF_CONTROLLER_TESTS ws_nerf_controller_test.cc)
  endif()
  wsnerf_test(wsnerf_controller_test
    SOURCES ${WSNERF_CONTROLLER_TESTS}
    DEPS wsnerf_controller wsnerf_ws_nerf_testing
    LABELS unit)
endif()
# --- end networks and controller parts ---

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
          ray_marching_test.cc sample_pruning_test.cc mixed_precision_test.cc field_test.cc
          renderer_test.cc
  DEPS wsnerf_ws_nerf_kernels
  LABELS unit)
wsnerf_benchmark(wsnerf_ws_nerf_bench SOURCES kernels_bench.cc DEPS wsnerf_ws_nerf_kernels)

# Fault injection (issue 14): a NaN in a parameter mid-run; weight files with wrong shapes,
# dtypes or non-finite values for the NAFNet, DINOv2 and LPIPS loaders.
wsnerf_test(wsnerf_trainer_faults_test SOURCES trainer_faults_test.cc
  DEPS wsnerf_ws_nerf wsnerf_ws_nerf_testing wsnerf_nafnet wsnerf_dinov2 wsnerf_metrics
  LABELS unit)
