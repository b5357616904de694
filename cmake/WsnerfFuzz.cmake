# libFuzzer targets for the file readers (issue 14): `x_fuzz.cc` beside the reader, built only with
# -DWSNERF_FUZZ=ON and clang, in a tree of their own (ci/fuzz.sh uses build-fuzz/). With the
# option on, all project code is compiled with -fsanitize=fuzzer-no-link (coverage feedback) plus
# the sanitizers in WSNERF_SANITIZE (ci/fuzz.sh passes address,undefined); the targets link
# -fsanitize=fuzzer. Off (the default), wsnerf_fuzz() does nothing.
option(WSNERF_FUZZ "Build the libFuzzer targets (*_fuzz.cc); needs clang" OFF)

if(WSNERF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WSNERF_FUZZ=ON needs clang (e.g. CXX=clang++-14); got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT WSNERF_SANITIZE MATCHES "fuzzer-no-link")
    if(WSNERF_SANITIZE)
      set(WSNERF_SANITIZE "${WSNERF_SANITIZE},fuzzer-no-link")
    else()
      set(WSNERF_SANITIZE "fuzzer-no-link")
    endif()
  endif()
endif()

# wsnerf_fuzz(NAME SOURCES ... DEPS ...): a libFuzzer executable in <build>/fuzz/.
function(wsnerf_fuzz name)
  if(NOT WSNERF_FUZZ)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  # No precompiled header: a target is one translation unit, so a PCH of its own costs more than
  # it saves.
  target_compile_options(${name} PRIVATE -Wall -Wextra -fsanitize=${WSNERF_SANITIZE}
                                         -fno-omit-frame-pointer -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=${WSNERF_SANITIZE} -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  set_property(GLOBAL APPEND PROPERTY WSNERF_FUZZ_TARGETS ${name})
endfunction()
