#include "engine/trainer/train_presets.h"

#include "core/error.h"

namespace wsnerf {

const std::vector<std::string>& TrainPresetNames() {
  static const std::vector<std::string> kNames = {"tiny", "quick", "paper"};
  return kNames;
}

Json TrainPreset(const std::string& name) {
  if (name == "tiny") {
    return Json::parse(R"({
      "iterations": 300,
      "sampler": {"patch_size": 16, "num_patches": 4},
      "field": {"encoding": {"num_levels": 8, "log2_table_size": 14, "max_resolution": 512},
                "density_hidden_width": 32, "color_hidden_width": 32, "color_hidden_layers": 1},
      "render": {"max_samples_per_ray": 48, "stratified": true, "random_background": true},
      "occupancy": {"resolution": 32, "warmup_steps": 64, "update_every": 8},
      "trajectory": {"num_virtual_cameras": 5},
      "lr_mlp_init": 2e-3, "lr_mlp_final": 2e-4,
      "checkpoint_every": 100, "log_every": 10, "probe_every": 100
    })");
  }
  if (name == "quick") {
    // Sized to the measured CPU trainer on 2 cores (~12-15k rays/s at 48 samples per ray): about
    // 2 minutes for nerf and sharp-oracle and 7 for bad-nerf (5 virtual cameras) on a 192x128
    // quick scene; see the README's status table. The trajectory rate is 10x BAD-NeRF's (which is
    // set for 200k steps): at 5e-4 the offsets reached RMS 0.0007 of the true blur's 0.023 in 600
    // steps and bad-nerf gained 0.04 dB over nerf; at 5e-3 -> 1e-3 +0.77 dB, at 1e-2 -> 2e-3
    // +0.69 dB (quick motion test scene).
    // The deformable kernel's rate (deblur-nerf) is 10x the official 5e-4 likewise. The kernel
    // starts at 25% of the run: the official start (1200 of 200k steps, kept as the default
    // fraction) comes after a NeRF has seen 1.2M rays, which at this length would be step 4, on
    // a field that has no geometry yet; the kernel then learned to explain the blurry views
    // with its offsets (reference weight 0.2 -> 0.11, training PSNR 24.6 dB) while the sharp
    // ray's test view fell (probe 17.2 -> 16.8 dB). Tuning seed 100 / 101, the main job's
    // configuration: start 0.006: 18.62 / 16.04 dB, 0.25: 22.45 / 20.13
    // (nerf 21.67 / 19.16, bad-nerf 22.72 / 20.39); the official rate 5e-4 with the early start:
    // 21.50 on seed 100. Reported on seed 0 (the main job): 17.30 -> 20.24 (nerf 19.53).
    // The occupancy threshold stays 0.01 (an opacity per step of (far - near) / 48), which skips
    // nothing here: the room scenes stay foggy within 600 steps (median cell 0.06 per step, the
    // untrained field 0.045). Skipping the fog costs quality: threshold 0.05 gave 31-40 samples
    // per ray at step 600 but sharp-oracle -0.16 dB on a second generated scene (float32;
    // 22.51 vs 22.53 on scene 0); 0.1: -0.23 dB; ema_decay 0.8: -0.24 dB; density_bias -3 (a
    // transparent start): the same fog by step 600.
    // A step's 2048 pixels are two 16-px patches (the guide losses' SSIM windows need whole
    // patches) and 1536 scatter pixels: at equal time per step, spreading the pixels over the
    // scene gained sharp-oracle +2.7 / +1.7 dB and bad-nerf +1.6 / +1.6 over patches alone
    // (the main job's half of it, chosen on tuning seeds 100 / 101; reported on seed 0, the main
    // job: sharp-oracle 21.26 -> 22.06, bad-nerf 19.48 -> 20.48, and seed 1: 20.02 -> 21.92,
    // 18.39 -> 20.03; docs/convergence_study.md).
    // The initial rates are 2x the defaults' (grid 1e-2, MLP 1e-2 before): on tuning seeds 100 /
    // 101 every method gained, sharp-oracle +0.34 / +0.31 dB, bad-nerf +0.29 / +0.20, ws-nerf
    // +0.29 / +0.12, deblur-nerf +0.09 / +0.21, deepdeblurrf +0.19 / +0.11, nerf +0.02 / +0.07,
    // at no cost in time (docs/convergence_study.md section 4). Reported on generator seed 0:
    // the main job (sharp-oracle 22.06 -> 22.41, every motion cell +0.04..+0.35) and the
    // reference matrix's scenes 001-002; not yet on a second reporting generator seed.
    return Json::parse(R"({
      "iterations": 600,
      "sampler": {"patch_size": 16, "num_patches": 2, "scatter_patch_size": 1,
                  "scatter_patches": 1536},
      "field": {"encoding": {"num_levels": 12, "log2_table_size": 16, "max_resolution": 1024},
                "color_hidden_layers": 1},
      "render": {"max_samples_per_ray": 48, "stratified": true, "random_background": true},
      "occupancy": {"resolution": 64, "warmup_steps": 64, "update_every": 16},
      "trajectory": {"num_virtual_cameras": 5},
      "lr_mlp_init": 2e-2, "lr_mlp_final": 3e-3, "lr_grid_init": 2e-2, "lr_grid_final": 3e-3,
      "lr_pose_init": 5e-3, "lr_pose_final": 1e-3,
      "lr_kernel_init": 5e-3, "lr_kernel_final": 1e-3, "kernel": {"start_fraction": 0.25},
      "checkpoint_every": 200, "log_every": 10, "probe_every": 100
    })");
  }
  if (name == "paper") {
    return Json::parse(R"({
      "iterations": 200000,
      "sampler": {"patch_size": 16, "num_patches": 16},
      "field": {"encoding": {"num_levels": 16, "log2_table_size": 19, "max_resolution": 2048}},
      "render": {"max_samples_per_ray": 128, "stratified": true, "random_background": true},
      "occupancy": {"resolution": 128, "warmup_steps": 256, "update_every": 16},
      "trajectory": {"num_virtual_cameras": 7},
      "checkpoint_every": 5000, "log_every": 100, "probe_every": 5000
    })");
  }
  std::string known;
  for (const std::string& n : TrainPresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw UserError("unknown training preset '" + name + "'; known presets: " + known);
}

}  // namespace wsnerf
