# Every dependency comes from a Debian 12 package (see ci/install_deps.sh and the README).
find_package(Torch REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs dnn calib3d)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Debian's static Ceres exports ATLAS's libf77blas/libatlas next to libblas, and FindBLAS (run
# for SuiteSparse by CeresConfig) prefers ATLAS too. Linked into our executables they precede
# libtorch, so libtorch's sgemm_ resolved to single-threaded ATLAS (measured: 67% of a training
# step in libatlas, one core busy). libblas.so (the update-alternatives choice: OpenBLAS)
# provides every symbol Ceres and SuiteSparse need: ask FindBLAS for it and drop ATLAS.
set(BLA_VENDOR Generic)
find_package(Ceres REQUIRED)
get_target_property(_ceres_links Ceres::ceres INTERFACE_LINK_LIBRARIES)
if(_ceres_links)
  list(FILTER _ceres_links EXCLUDE REGEX "lib(f77blas|atlas)\\.so")
  set_target_properties(Ceres::ceres PROPERTIES INTERFACE_LINK_LIBRARIES "${_ceres_links}")
endif()
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
# at::parallel_for is a header template: without -fopenmp in *our* compile it silently runs
# the whole range on the calling thread (ATen's INTRA_OP_PARALLEL is keyed on _OPENMP), so every
# fused kernel was single-threaded. Debian's libtorch uses libgomp; so do we.
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
# Debian's OpenImageIOConfig.cmake references the command-line tools of openimageio-tools and
# fails without them; the library itself is found through pkg-config.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
if(WSNERF_WITH_TESTS)
  find_package(GTest REQUIRED)
endif()
if(WSNERF_WITH_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# libtorch's exported flags carry -D_GLIBCXX_USE_CXX11_ABI; its include dirs are marked SYSTEM
# below so that -Wall -Wextra applies to our code only.
add_library(wsnerf_torch INTERFACE)
target_link_libraries(wsnerf_torch INTERFACE ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX)
target_include_directories(wsnerf_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
if(TORCH_CXX_FLAGS)
  separate_arguments(_torch_flags UNIX_COMMAND "${TORCH_CXX_FLAGS}")
  target_compile_options(wsnerf_torch INTERFACE ${_torch_flags})
endif()
