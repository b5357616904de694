# The wsnerf executable: main(), the subcommand table and one <name>_command.cc per subcommand.
file(GLOB WSNERF_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
# The library each subcommand needs; a subcommand whose library is not built (see
# WSNERF_FOLDERS) is left out of the executable and of its table.
set(WSNERF_COMMAND_LIBRARIES
    eval:wsnerf_metrics niqe_fit:wsnerf_metrics generate:wsnerf_datasets colmap:wsnerf_datasets
    train:wsnerf_methods render:wsnerf_methods bench:wsnerf_reports tables:wsnerf_reports
    regress:wsnerf_reports report:wsnerf_reports adapter:wsnerf_baselines_adapters
    train_deblur:wsnerf_networks plot:wsnerf_plot)
foreach(entry ${WSNERF_COMMAND_LIBRARIES})
  string(REPLACE ":" ";" pair ${entry})
  list(GET pair 0 command)
  list(GET pair 1 lib)
  if(NOT TARGET ${lib})
    list(REMOVE_ITEM WSNERF_COMMAND_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${command}_command.cc)
  endif()
endforeach()
add_executable(wsnerf main.cc commands.cc cli.cc ${WSNERF_COMMAND_SOURCES})
target_link_libraries(wsnerf PRIVATE wsnerf_core CLI11::CLI11 ${OpenCV_LIBS})
# Libraries of the other folders join as they are built.
foreach(folder metrics datasets engine networks ws_nerf methods baselines_adapters reports)
  if(TARGET wsnerf_${folder})
    target_link_libraries(wsnerf PRIVATE wsnerf_${folder})
    string(TOUPPER ${folder} upper)
    target_compile_definitions(wsnerf PRIVATE WSNERF_HAVE_${upper})
  endif()
endforeach()
wsnerf_target_options(wsnerf)
set_target_properties(wsnerf PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# `tables` shows the paper's numbers from configs/ of the source tree by default.
target_compile_definitions(wsnerf PRIVATE WSNERF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

wsnerf_test(wsnerf_apps_test SOURCES apps_test.cc DEPS wsnerf_core LABELS e2e
  RUNS_WSNERF)
if(TARGET wsnerf_apps_test)
  # The CLI test checks the subcommands the executable was built with: it gets the executable's
  # WSNERF_HAVE_<FOLDER> definitions (after the test target exists) and WSNERF_HAVE_PLOT, which
  # reaches the executable through wsnerf_plot's INTERFACE definitions.
  get_target_property(_wsnerf_defs wsnerf COMPILE_DEFINITIONS)
  list(FILTER _wsnerf_defs INCLUDE REGEX "^WSNERF_HAVE_")
  target_compile_definitions(wsnerf_apps_test PRIVATE ${_wsnerf_defs})
  if(TARGET wsnerf_plot)
    target_compile_definitions(wsnerf_apps_test PRIVATE WSNERF_HAVE_PLOT)
  endif()
endif()
