# The training loop (SPEC 5 "Trainer"): options and presets, checkpoints, telemetry, the
# trainer with its hooks (the seam through which guided methods act).
wsnerf_library(wsnerf_trainer
  SOURCES train_options.cc train_presets.cc checkpoint.cc telemetry.cc trainer.cc
  DEPS wsnerf_blur wsnerf_field wsnerf_core wsnerf_torch)
# A small plane scene with a known blur, shared by the tests of every folder above.
wsnerf_library(wsnerf_trainer_testing SOURCES trainer_test_scene.cc DEPS wsnerf_trainer)

wsnerf_test(wsnerf_trainer_test
  SOURCES trainer_test.cc deformable_kernel_trainer_test.cc trainer_faults_test.cc
  DEPS wsnerf_trainer wsnerf_trainer_testing
  LABELS unit)
wsnerf_benchmark(wsnerf_trainer_bench SOURCES trainer_bench.cc
  DEPS wsnerf_trainer wsnerf_trainer_testing)
