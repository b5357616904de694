wsnerf_library(wsnerf_core
  SOURCES
    atomic_file.cc camera.cc environment.cc image.cc image_io.cc json_config.cc logging.cc
    mat_file.cc npy.cc progress.cc safetensors.cc scene.cc seed.cc sha256.cc weights.cc
  DEPS
    wsnerf_torch Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE_DEPS
    PkgConfig::OIIO PkgConfig::MATIO OpenSSL::Crypto Threads::Threads ${CMAKE_DL_LIBS})

# The git commit is resolved at configure time; "unknown" outside a checkout.
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE WSNERF_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT WSNERF_GIT_COMMIT)
  set(WSNERF_GIT_COMMIT unknown)
endif()
set_source_files_properties(environment.cc PROPERTIES COMPILE_DEFINITIONS
    "WSNERF_VERSION=\"${PROJECT_VERSION}\";WSNERF_GIT_COMMIT=\"${WSNERF_GIT_COMMIT}\"")

wsnerf_test(wsnerf_core_test
  SOURCES
    atomic_file_test.cc camera_test.cc image_test.cc image_io_test.cc json_config_test.cc
    mat_file_test.cc npy_test.cc progress_test.cc safetensors_test.cc scene_test.cc sha256_test.cc
  DEPS wsnerf_core
  LABELS unit)

wsnerf_benchmark(wsnerf_core_bench SOURCES image_bench.cc DEPS wsnerf_core)
