# datasets/: scene formats, the procedural BlurRF-like generator (scenes, ray tracer, blur and
# RSBlur realism synthesis), COLMAP pose preprocessing and Sim(3) alignment.
wsnerf_library(wsnerf_datasets
  SOURCES
    blur_synthesis.cc colmap_model.cc colmap_runner.cc generator.cc procedural_scene.cc
    ray_tracer.cc realism.cc scene_io.cc sim3_alignment.cc
  DEPS
    wsnerf_core Ceres::ceres
  PRIVATE_DEPS
    ${OpenCV_LIBS} Threads::Threads)

wsnerf_test(wsnerf_datasets_test
  SOURCES
    blur_synthesis_test.cc colmap_model_test.cc generator_test.cc ray_tracer_test.cc
    realism_test.cc scene_io_test.cc sim3_alignment_test.cc
  DEPS wsnerf_datasets
  LABELS unit)

# Runs the real `colmap` program on a tiny generated scene (needs /usr/bin/colmap).
wsnerf_test(wsnerf_datasets_e2e_test
  SOURCES colmap_e2e_test.cc
  DEPS wsnerf_datasets
  LABELS e2e
  TIMEOUT 600)

wsnerf_benchmark(wsnerf_datasets_bench SOURCES generator_bench.cc DEPS wsnerf_datasets)
