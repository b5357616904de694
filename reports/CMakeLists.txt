# Files the HTML report inlines, compiled into the binary as byte arrays at build time so that
# report.html opens offline: its plotting library, Chart.js (reports/vendor/chartjs/, MIT), and
# the page's own style sheet and scripts (reports/html/). wsnerf_embed_file(<file> <symbol>
# <generated .cc>) defines `SYMBOL[]` and `SYMBOLSize` there (reports/html_assets.cc reads them)
# and adds the .cc to _wsnerf_embedded_cc.
set(_wsnerf_embedded_cc "")
function(wsnerf_embed_file input symbol output)
  add_custom_command(
    OUTPUT ${output}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${input} -DOUTPUT=${output}
            -DSYMBOL=${symbol} -P ${CMAKE_CURRENT_SOURCE_DIR}/vendor/embed_file.cmake
    DEPENDS ${input} ${CMAKE_CURRENT_SOURCE_DIR}/vendor/embed_file.cmake
    COMMENT "Embedding ${input} into the HTML report"
    VERBATIM)
  set_source_files_properties(${output} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  set(_wsnerf_embedded_cc ${_wsnerf_embedded_cc} ${output} PARENT_SCOPE)
endfunction()
wsnerf_embed_file(${CMAKE_CURRENT_SOURCE_DIR}/vendor/chartjs/chart.umd.min.js kWsnerfChartJs
                  ${CMAKE_CURRENT_BINARY_DIR}/chartjs_embedded.cc)
wsnerf_embed_file(${CMAKE_CURRENT_SOURCE_DIR}/html/report.css kWsnerfReportCss
                  ${CMAKE_CURRENT_BINARY_DIR}/report_css_embedded.cc)
wsnerf_embed_file(${CMAKE_CURRENT_SOURCE_DIR}/html/error_capture.js kWsnerfErrorCaptureJs
                  ${CMAKE_CURRENT_BINARY_DIR}/error_capture_js_embedded.cc)
wsnerf_embed_file(${CMAKE_CURRENT_SOURCE_DIR}/html/report.js kWsnerfReportJs
                  ${CMAKE_CURRENT_BINARY_DIR}/report_js_embedded.cc)

wsnerf_library(wsnerf_reports
  SOURCES matrix.cc matrix_progress.cc quick_job.cc real_split_niqe.cc regress.cc result_store.cc
          runner.cc
          significance.cc tables.cc html_assets.cc html_charts.cc html_escape.cc html_images.cc
          html_report.cc html_tables.cc ${_wsnerf_embedded_cc}
  DEPS wsnerf_core wsnerf_methods wsnerf_networks wsnerf_datasets fmt::fmt
  PRIVATE_DEPS PkgConfig::OIIO)
# Matrix entries external:<method> resolve and run through baselines_adapters/ (when built).
if(TARGET wsnerf_baselines_adapters)
  target_link_libraries(wsnerf_reports PUBLIC wsnerf_baselines_adapters)
  target_compile_definitions(wsnerf_reports PUBLIC WSNERF_HAVE_ADAPTERS)
endif()

# Telemetry plots (`wsnerf plot`) draw with PLplot: libplplot-dev to build, plplot-driver-cairo
# (its pngcairo driver, loaded at run time) to write PNGs. Optional: without either, wsnerf_plot,
# its test and the subcommand are left out. GLOBAL: the executable in apps/ links it too.
pkg_check_modules(PLPLOT QUIET IMPORTED_TARGET GLOBAL plplot-c++ plplot)
set(_wsnerf_plot_missing "")
if(NOT PLPLOT_FOUND)
  set(_wsnerf_plot_missing "PLplot (Debian: libplplot-dev)")
else()
  pkg_get_variable(PLPLOT_DRIVER_DIR plplot drvdir)
  if(NOT EXISTS "${PLPLOT_DRIVER_DIR}/cairo.driver_info")
    set(_wsnerf_plot_missing "PLplot's cairo driver (Debian: plplot-driver-cairo)")
  endif()
endif()
if(_wsnerf_plot_missing)
  wsnerf_not_built("${_wsnerf_plot_missing} not found: `wsnerf plot` and wsnerf_plot_test")
else()
  wsnerf_library(wsnerf_plot SOURCES plot.cc reward_signal.cc DEPS wsnerf_core PRIVATE_DEPS PkgConfig::PLPLOT)
  # Whoever links the reports gets the plots (and WSNERF_HAVE_PLOT for the subcommand table).
  target_compile_definitions(wsnerf_plot INTERFACE WSNERF_HAVE_PLOT)
  target_link_libraries(wsnerf_reports PUBLIC wsnerf_plot)
  wsnerf_test(wsnerf_plot_test SOURCES plot_test.cc reward_signal_test.cc DEPS wsnerf_plot ${OpenCV_LIBS} LABELS unit)
endif()

wsnerf_test(wsnerf_reports_test
  SOURCES matrix_test.cc matrix_progress_test.cc quick_job_test.cc regress_test.cc
          significance_test.cc tables_test.cc html_report_test.cc
  DEPS wsnerf_reports ${OpenCV_LIBS}
  LABELS unit)

# html_report_e2e_test: `wsnerf report` on a synthetic folder of runs, opened in headless
# Chromium (Debian `chromium`; skipped with a message where it is missing), ~30 s.
wsnerf_test(wsnerf_html_report_e2e_test
  SOURCES html_report_e2e_test.cc
  DEPS wsnerf_core ${OpenCV_LIBS}
  LABELS e2e
  TIMEOUT 300
  RUNS_WSNERF)

# regress_e2e_test: the tiny matrix against configs/baselines/tiny.json (~3 min on 2 cores).
wsnerf_test(wsnerf_reports_e2e_test
  SOURCES quick_e2e_test.cc regress_e2e_test.cc
  DEPS wsnerf_core
  LABELS e2e
  TIMEOUT 900
  RUNS_WSNERF)

# kill_resume_e2e_test: `wsnerf bench` killed with SIGKILL in the middle of a job (the runner
# alone, whose job must die with it, then its process group) and rerun: nothing finished is
# redone, truncated results.json files are not done, the job resumes bit-identically (~1 min on
# 2 cores).
wsnerf_test(wsnerf_kill_resume_e2e_test
  SOURCES kill_resume_e2e_test.cc
  DEPS wsnerf_core
  LABELS e2e
  TIMEOUT 600
  RUNS_WSNERF)

# slurm_e2e_test: a real single-node Slurm (its own munged, slurmctld and slurmd in a temporary
# folder, free ports) runs `bench --slurm`'s array and afterany tables job; the tables must equal
# a local run's (~1-1.5 min on 2 cores). Skipped with a message unless root with slurm-wlm and
# munge installed. Label `slurm` only (not also e2e, so that `ctest -L e2e` stays local): CI runs
# it (every label but `slow`); `ctest -LE slurm` leaves it out, `ctest -L slurm` runs it alone.
wsnerf_test(wsnerf_slurm_e2e_test
  SOURCES slurm_e2e_test.cc
  DEPS wsnerf_core
  LABELS slurm
  TIMEOUT 600
  RUNS_WSNERF)

# libFuzzer target for matrix files (-DWSNERF_FUZZ=ON with clang; ci/fuzz.sh).
wsnerf_fuzz(matrix_fuzz SOURCES matrix_fuzz.cc DEPS wsnerf_reports)

# colmap_matrix_e2e_test: a matrix with "poses": "colmap" on two tiny scenes, one with views
# that cannot register (the real colmap program; skipped with a message where it is missing):
# COLMAP once per scene content, the job on estimated poses, the failed job in the tables
# (~60 s on 2 cores).
wsnerf_test(wsnerf_colmap_matrix_e2e_test
  SOURCES colmap_matrix_e2e_test.cc
  DEPS wsnerf_core
  LABELS e2e
  TIMEOUT 600
  RUNS_WSNERF)
