# datasets/: scene formats, the procedural BlurRF-like generator (scenes, ray tracer, blur and
# RSBlur realism synthesis), COLMAP pose preprocessing and Sim(3) alignment.
wsnerf_library(wsnerf_datasets
  SOURCES
    blur_synthesis.cc colmap_model.cc colmap_runner.cc colmap_scene.cc generator.cc
    generator_options.cc pose_files.cc procedural_scene.cc ray_tracer.cc realism.cc scene_io.cc
    sim3_alignment.cc
  DEPS
    wsnerf_core Ceres::ceres
  PRIVATE_DEPS
    ${OpenCV_LIBS} Threads::Threads)

wsnerf_test(wsnerf_datasets_test
  SOURCES
    blur_synthesis_test.cc colmap_model_test.cc generator_test.cc ray_tracer_test.cc
    colmap_scene_test.cc realism_test.cc scene_io_test.cc sim3_alignment_test.cc
  DEPS wsnerf_datasets
  LABELS unit)

# Runs the real `colmap` program on a tiny generated scene (needs /usr/bin/colmap).
wsnerf_test(wsnerf_datasets_e2e_test
  SOURCES colmap_e2e_test.cc
  DEPS wsnerf_datasets
  LABELS e2e
  TIMEOUT 600)

wsnerf_benchmark(wsnerf_datasets_bench SOURCES generator_bench.cc DEPS wsnerf_datasets)

# libFuzzer targets (-DWSNERF_FUZZ=ON with clang; ci/fuzz.sh).
wsnerf_fuzz(colmap_model_fuzz SOURCES colmap_model_fuzz.cc DEPS wsnerf_datasets)
wsnerf_fuzz(scene_io_fuzz SOURCES scene_io_fuzz.cc DEPS wsnerf_datasets)

# The bad-input matrix (docs/bad_input_matrix.md): every input kind the harness reads x missing,
# empty, truncated, wrong type, wrong size, non-finite. It reads matrix files, configs and weights
# too, so it links the folders above datasets/ and is built only when they are.
if("reports" IN_LIST WSNERF_FOLDERS AND "methods" IN_LIST WSNERF_FOLDERS)
  wsnerf_test(wsnerf_bad_input_test SOURCES bad_input_test.cc
    DEPS wsnerf_datasets wsnerf_reports wsnerf_networks
    LABELS unit)
endif()
