wsnerf_library(wsnerf_reports
  SOURCES matrix.cc result_store.cc runner.cc tables.cc
  DEPS wsnerf_core wsnerf_methods fmt::fmt)

wsnerf_test(wsnerf_reports_test
  SOURCES matrix_test.cc tables_test.cc
  DEPS wsnerf_reports
  LABELS unit)

wsnerf_test(wsnerf_reports_e2e_test
  SOURCES quick_e2e_test.cc
  DEPS wsnerf_core
  LABELS e2e
  TIMEOUT 900)
if(TARGET wsnerf_reports_e2e_test)
  target_compile_definitions(wsnerf_reports_e2e_test PRIVATE WSNERF_EXE="$<TARGET_FILE:wsnerf>")
  add_dependencies(wsnerf_reports_e2e_test wsnerf)
endif()
