wsnerf_library(wsnerf_metrics
  SOURCES
    arniqa.cc evaluate_renders.cc image_set.cc lpips.cc metric_registry.cc niqe.cc niqe_bundled_model.cc
    niqe_ordering.cc
    onnx_nriqa.cc probe_quality.cc protocol.cc psnr.cc ssim.cc
  DEPS
    wsnerf_core ${OpenCV_LIBS} Eigen3::Eigen)
# The official NIQE pristine model ships in data/ (with its NOTICE): NIQE is computed by default.
# One source file knows the path (the others keep their precompiled header).
set_source_files_properties(niqe_bundled_model.cc PROPERTIES
    SKIP_PRECOMPILE_HEADERS ON
    COMPILE_DEFINITIONS
      "WSNERF_BUNDLED_NIQE_MODEL=\"${CMAKE_CURRENT_SOURCE_DIR}/data/niqe_modelparameters.mat\"")

# Small, hand-checkable cases of every stage.
wsnerf_test(wsnerf_metrics_test
  SOURCES
    arniqa_test.cc evaluate_renders_test.cc lpips_test.cc niqe_test.cc niqe_ordering_test.cc onnx_nriqa_test.cc
    probe_quality_test.cc
    protocol_test.cc psnr_test.cc ssim_test.cc
  DEPS wsnerf_metrics
  LABELS unit)

# Reference values: the SSIM/PSNR table, NIQE of the official code, the ARNIQA fixture's score
# computed independently by tools/make_arniqa_fixture.py (PyTorch).
wsnerf_test(wsnerf_metrics_calibration_test
  SOURCES calibration_test.cc
  DEPS wsnerf_metrics
  LABELS calibration)

# `wsnerf eval` / `wsnerf niqe-fit` end to end on the calibration images.
wsnerf_test(wsnerf_metrics_e2e_test
  SOURCES metrics_e2e_test.cc
  DEPS wsnerf_core
  LABELS e2e
  RUNS_WSNERF)

wsnerf_benchmark(wsnerf_metrics_bench SOURCES metrics_bench.cc DEPS wsnerf_metrics)
