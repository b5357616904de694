# The wsnerf executable: main(), the subcommand table and one <name>_command.cc per subcommand.
file(GLOB WSNERF_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
add_executable(wsnerf main.cc commands.cc cli.cc ${WSNERF_COMMAND_SOURCES})
target_link_libraries(wsnerf PRIVATE wsnerf_core CLI11::CLI11 ${OpenCV_LIBS})
# Libraries of the other folders join as they are built.
foreach(lib wsnerf_metrics wsnerf_datasets wsnerf_ws_nerf wsnerf_methods wsnerf_baselines_adapters
            wsnerf_reports)
  if(TARGET ${lib})
    target_link_libraries(wsnerf PRIVATE ${lib})
  endif()
endforeach()
wsnerf_target_options(wsnerf)
set_target_properties(wsnerf PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

wsnerf_test(wsnerf_apps_test SOURCES apps_test.cc DEPS wsnerf_core LABELS e2e)
if(TARGET wsnerf_apps_test)
  target_compile_definitions(wsnerf_apps_test PRIVATE WSNERF_EXE="$<TARGET_FILE:wsnerf>")
  add_dependencies(wsnerf_apps_test wsnerf)
endif()
