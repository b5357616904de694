# networks/: the 2D networks shared by DeepDeblurRF and WS-NeRF (SPEC 6 "2D executor",
# "World-state observer", SPEC 7): NAFNet N0/Ng and their training (`wsnerf train-deblur`),
# the frozen DINOv2 ViT-S/14, the 2D estimates D a guided run trains towards and the guide loss
# (L1 + SSIM), and the NIQE model of the reward that train-deblur fits beside the executors.
wsnerf_library(wsnerf_networks
  SOURCES nafnet.cc dinov2.cc ssim_loss.cc guide_targets.cc reward_model.cc
          deblur_options.cc deblur_presets.cc deblur_data.cc deblur_augment.cc
          proxy_degradation.cc deblur_stage_trainer.cc deblur_bootstrap.cc deblur_validation.cc
          deblur_training.cc
  DEPS wsnerf_engine wsnerf_datasets wsnerf_metrics wsnerf_core wsnerf_torch)

# wsnerf_metrics: the SSIM loss test compares with the evaluation SSIM.
wsnerf_test(wsnerf_networks_test
  SOURCES nafnet_test.cc dinov2_test.cc ssim_loss_test.cc guide_targets_test.cc
          deblur_training_test.cc weight_faults_test.cc
  DEPS wsnerf_networks wsnerf_trainer_testing
  LABELS unit)
# train-deblur end to end on generated tiny data: the tiny preset and the bootstrap render
# input (~2-3 minutes on 2 cores).
wsnerf_test(wsnerf_networks_e2e_test SOURCES deblur_training_e2e_test.cc DEPS wsnerf_networks
  LABELS e2e)
