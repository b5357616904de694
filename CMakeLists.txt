cmake_minimum_required(VERSION 3.18)
project(wsnerf VERSION 0.1.0 LANGUAGES CXX)

option(WSNERF_WITH_TESTS "Build the GoogleTest suites" ON)
option(WSNERF_WITH_BENCHMARKS "Build the Google Benchmark programs" ON)
set(WSNERF_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

include(WsnerfDependencies)
include(WsnerfHelpers)

if(WSNERF_WITH_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

# Folders in the dependency order of SPEC section 1. A folder joins the build once it has code.
add_subdirectory(core)
set(WSNERF_FOLDERS "metrics;datasets;ws_nerf;methods;baselines_adapters;reports" CACHE STRING
    "Folders above core/ to build (a subset speeds up work on one folder)")
foreach(dir ${WSNERF_FOLDERS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(apps)
