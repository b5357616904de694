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

# Folders in the dependency order of SPEC section 1 (each links only folders before it).
add_subdirectory(core)
set(WSNERF_ALL_FOLDERS metrics datasets engine networks ws_nerf methods baselines_adapters reports)
set(WSNERF_FOLDERS "${WSNERF_ALL_FOLDERS}" CACHE STRING
    "Folders above core/ to build (a subset speeds up work on one folder)")
foreach(dir ${WSNERF_ALL_FOLDERS})
  if(dir IN_LIST WSNERF_FOLDERS)
    add_subdirectory(${dir})
  else()
    wsnerf_not_built("${dir}/ is not in WSNERF_FOLDERS")
  endif()
endforeach()
add_subdirectory(apps)

get_property(_wsnerf_not_built GLOBAL PROPERTY WSNERF_NOT_BUILT)
string(REPLACE ";" "\n" _wsnerf_not_built_lines "${_wsnerf_not_built}")
file(WRITE ${CMAKE_BINARY_DIR}/not_built.txt "${_wsnerf_not_built_lines}")
