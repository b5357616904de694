# zlib: the MAT reader inflates compressed variables itself to validate them (core/mat_file.cc).
find_package(ZLIB REQUIRED)
wsnerf_library(wsnerf_core
  SOURCES
    atomic_file.cc caching_cpu_allocator.cc camera.cc environment.cc image.cc image_io.cc json_config.cc logging.cc
    mat_file.cc npy.cc process.cc progress.cc safetensors.cc scene.cc seed.cc sha256.cc weights.cc
    run_folder.cc
    telemetry_file.cc
  DEPS
    wsnerf_torch Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE_DEPS
    PkgConfig::OIIO PkgConfig::MATIO ZLIB::ZLIB OpenSSL::Crypto Threads::Threads ${CMAKE_DL_LIBS})

# The git commit is resolved at every build (not at configure time, which goes stale).
set(_git_commit_source ${CMAKE_BINARY_DIR}/generated/git_commit.cc)
add_custom_target(wsnerf_git_commit
    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${_git_commit_source}
            -P ${CMAKE_SOURCE_DIR}/cmake/WsnerfGitCommit.cmake
    BYPRODUCTS ${_git_commit_source}
    COMMENT "git commit of the build"
    VERBATIM)
target_sources(wsnerf_core PRIVATE ${_git_commit_source})
set_source_files_properties(${_git_commit_source} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
add_dependencies(wsnerf_core wsnerf_git_commit)
set_source_files_properties(environment.cc PROPERTIES COMPILE_DEFINITIONS
    "WSNERF_VERSION=\"${PROJECT_VERSION}\"")

wsnerf_test(wsnerf_core_test
  SOURCES
    atomic_file_test.cc camera_test.cc image_test.cc image_io_test.cc json_config_test.cc
    mat_file_test.cc npy_test.cc process_test.cc progress_test.cc safetensors_test.cc scene_test.cc
    sha256_test.cc
    run_folder_test.cc
    telemetry_file_test.cc
  DEPS wsnerf_core
  LABELS unit)

# Its own program: the allocator is installed once per process (with a small cap for the test).
wsnerf_test(wsnerf_caching_cpu_allocator_test
  SOURCES caching_cpu_allocator_test.cc
  DEPS wsnerf_core
  LABELS unit)

wsnerf_benchmark(wsnerf_core_bench SOURCES image_bench.cc DEPS wsnerf_core)

# libFuzzer targets (-DWSNERF_FUZZ=ON with clang; ci/fuzz.sh).
wsnerf_fuzz(npy_fuzz SOURCES npy_fuzz.cc DEPS wsnerf_core)
wsnerf_fuzz(safetensors_fuzz SOURCES safetensors_fuzz.cc DEPS wsnerf_core)
wsnerf_fuzz(mat_file_fuzz SOURCES mat_file_fuzz.cc DEPS wsnerf_core)
wsnerf_fuzz(json_config_fuzz SOURCES json_config_fuzz.cc DEPS wsnerf_core)
wsnerf_fuzz(image_io_fuzz SOURCES image_io_fuzz.cc DEPS wsnerf_core)
