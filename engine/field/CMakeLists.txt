# The radiance field and its rendering (SPEC 5 "Representation", "Kernels", "Sampling").
wsnerf_library(wsnerf_field
  SOURCES hash_encoding.cc sh_encoding.cc contraction.cc mixed_precision.cc field.cc
          occupancy_grid.cc ray_marching.cc sample_pruning.cc compositing.cc renderer.cc
          patch_sampler.cc
  DEPS wsnerf_core wsnerf_torch)

# Parity, gradcheck, determinism and a tiny fit (fast).
wsnerf_test(wsnerf_field_test
  SOURCES hash_encoding_test.cc sh_encoding_test.cc contraction_test.cc compositing_test.cc
          ray_marching_test.cc sample_pruning_test.cc mixed_precision_test.cc field_test.cc
          renderer_test.cc patch_sampler_test.cc
  DEPS wsnerf_field
  LABELS unit)
wsnerf_benchmark(wsnerf_field_bench SOURCES kernels_bench.cc DEPS wsnerf_field)
