# ws_nerf: the radiance-field engine (SPEC 5). The kernel/field sources (hash encoding, SH,
# contraction, occupancy grid, ray marching, compositing, renderer) are owned by the kernels
# part; the trainer part appends to WSNERF_WS_NERF_TRAINER_SOURCES / _TRAINER_TESTS in the
# marked block below.
set(WSNERF_WS_NERF_KERNEL_SOURCES)
set(WSNERF_WS_NERF_TRAINER_SOURCES)
set(WSNERF_WS_NERF_TRAINER_TESTS)
set(WSNERF_WS_NERF_TRAINER_DEPS)

# --- trainer sources ---
# list(APPEND WSNERF_WS_NERF_TRAINER_SOURCES patch_sampler.cc ...)
# --- end trainer sources ---

set(_ws_nerf_sources ${WSNERF_WS_NERF_KERNEL_SOURCES} ${WSNERF_WS_NERF_TRAINER_SOURCES})
if(NOT _ws_nerf_sources)
  return()
endif()
wsnerf_library(wsnerf_ws_nerf
  SOURCES ${_ws_nerf_sources}
  DEPS wsnerf_core wsnerf_torch ${WSNERF_WS_NERF_TRAINER_DEPS})
