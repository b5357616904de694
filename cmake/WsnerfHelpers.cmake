set(WSNERF_SHARED_DATA_DEFAULT "${CMAKE_SOURCE_DIR}/../shared/data"
    CACHE PATH "Reference data folder the tests read (never copied into the repository)")

# A part of the build left out at configure time (a folder outside WSNERF_FOLDERS, a missing
# optional package) is listed in not_built.txt of the build folder, which ci/test.sh counts. Under
# CI (CI=true in the environment) it is a configure error instead: tests that vanish at configure
# time must not let a run look green.
function(wsnerf_not_built what)
  if("$ENV{CI}" STREQUAL "true")
    message(FATAL_ERROR "${what}. CI=true: every folder, program and test must be built.")
  endif()
  message(STATUS "NOT BUILT: ${what}")
  set_property(GLOBAL APPEND PROPERTY WSNERF_NOT_BUILT "${what}")
endfunction()

# wsnerf_folder_requires(FOLDER TARGETS...): leaves the calling folder out of the build (and says
# so through wsnerf_not_built) unless every target it links is defined.
macro(wsnerf_folder_requires folder)
  set(_wsnerf_missing "")
  foreach(_wsnerf_t ${ARGN})
    if(NOT TARGET ${_wsnerf_t})
      list(APPEND _wsnerf_missing ${_wsnerf_t})
    endif()
  endforeach()
  if(_wsnerf_missing)
    wsnerf_not_built("${folder}/ needs ${_wsnerf_missing} (outside WSNERF_FOLDERS?)")
    return()
  endif()
endmacro()

option(WSNERF_PCH "Precompile the ATen and JSON headers once for the whole build (faster builds)" ON)

# Parsing <ATen/ATen.h> costs ~5 s per translation unit; a precompiled header pays it once. One
# header serves every target (REUSE_FROM): a header per target cost 278 MB each, 15 GB for the 53
# targets, and a CI machine ran out of disk on it. Its owner is a library of one empty source,
# made on first use with the options every target gets (sanitizers included), so GCC accepts the
# header everywhere (-Winvalid-pch would say otherwise).
function(wsnerf_pch_owner)
  if(TARGET wsnerf_pch)
    return()
  endif()
  set(source "${CMAKE_BINARY_DIR}/wsnerf_pch.cc")
  file(WRITE "${source}" "// Owner of the build's one precompiled header.\n")
  add_library(wsnerf_pch STATIC "${source}")
  target_link_libraries(wsnerf_pch PUBLIC wsnerf_torch nlohmann_json::nlohmann_json)
  target_precompile_headers(wsnerf_pch PRIVATE <ATen/ATen.h> <nlohmann/json.hpp>)
  wsnerf_target_options(wsnerf_pch)
endfunction()

# Compile options for project code: warnings on, sanitizers when asked, precompiled headers.
function(wsnerf_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(WSNERF_PCH AND NOT target STREQUAL "wsnerf_pch")
    wsnerf_pch_owner()
    target_precompile_headers(${target} REUSE_FROM wsnerf_pch)
  endif()
  if(WSNERF_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=${WSNERF_SANITIZE} -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=${WSNERF_SANITIZE})
  endif()
endfunction()

# wsnerf_library(NAME SOURCES ... DEPS ...): one library target per source folder.
function(wsnerf_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  wsnerf_target_options(${name})
  if(WSNERF_SANITIZE)
    target_link_options(${name} PUBLIC -fsanitize=${WSNERF_SANITIZE})
  endif()
endfunction()

# wsnerf_test(NAME SOURCES ... DEPS ... LABELS ... [TIMEOUT s] [RUNS_WSNERF]): a GoogleTest
# binary whose cases are registered one by one in CTest with the given labels. RUNS_WSNERF: the
# test runs the `wsnerf` executable (WSNERF_EXE names it; it is built first).
function(wsnerf_test name)
  if(NOT WSNERF_WITH_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "RUNS_WSNERF" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
      WSNERF_SHARED_DATA_DEFAULT="${WSNERF_SHARED_DATA_DEFAULT}"
      WSNERF_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      WSNERF_BINARY_DIR="${CMAKE_BINARY_DIR}")
  wsnerf_target_options(${name})
  if(ARG_RUNS_WSNERF)
    target_compile_definitions(${name} PRIVATE WSNERF_EXE="$<TARGET_FILE:wsnerf>")
    add_dependencies(${name} wsnerf)
  endif()
  gtest_discover_tests(${name}
      DISCOVERY_MODE PRE_TEST
      DISCOVERY_TIMEOUT 60
      PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  # The labels are set by a script that ctest includes after the discovered tests: CMake 3.25's
  # PRE_TEST discovery splits every property value at ';', so a second label passed through
  # PROPERTIES would become a property name of its own. The discovery script leaves the test
  # names in ${name}_TESTS.
  set(labels_script "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
  # A GTEST_SKIP case would count as passed; SKIP_REGULAR_EXPRESSION makes ctest report it as
  # skipped, and ci/test.sh fails a CI run that skipped anything.
  file(WRITE "${labels_script}"
       "if(${name}_TESTS)\n"
       "  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${ARG_LABELS}\"\n"
       "                      SKIP_REGULAR_EXPRESSION [=[\\[  SKIPPED \\]]=])\n"
       "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_script}")
endfunction()

# wsnerf_benchmark(NAME SOURCES ... DEPS ...): a Google Benchmark program (not a test).
function(wsnerf_benchmark name)
  if(NOT WSNERF_WITH_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  wsnerf_target_options(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()
include(WsnerfFuzz)
