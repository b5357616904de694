# Blur formation models of the native baselines (SPEC 5 "Blur formation", SPEC 6 "Native
# baselines"): BAD-NeRF's per-view camera trajectory and virtual cameras, Deblur-NeRF's
# deformable sparse kernel. The trainer (engine/trainer) synthesizes blurry pixels with them.
wsnerf_library(wsnerf_blur
  SOURCES camera_trajectory.cc blur_formation.cc deformable_kernel.cc
  DEPS wsnerf_field wsnerf_core wsnerf_torch)

wsnerf_test(wsnerf_blur_test
  SOURCES camera_trajectory_test.cc blur_formation_test.cc deformable_kernel_test.cc
  DEPS wsnerf_blur
  LABELS unit)
