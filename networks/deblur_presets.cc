// The train-deblur presets (networks/deblur_training.h).
#include <string>
#include <vector>

#include "core/error.h"
#include "engine/trainer/train_presets.h"
#include "networks/deblur_training.h"

namespace wsnerf {
namespace {

// A `wsnerf train` preset as the field of a bootstrap fit: the fit's targets are N0's deblurred
// images, so the preset's blur-model keys go (null in a merge patch removes the key), and a fit
// is neither checkpointed (a killed session fits again) nor probed. `patch`: the preset's own
// changes (JSON text, parsed like the preset so that the config holds the same number types).
Json BootstrapFieldOf(const std::string& preset, const char* patch) {
  Json trainer = TrainPreset(preset);
  trainer.merge_patch(Json::parse(R"({
    "trajectory": null, "lr_pose_init": null, "lr_pose_final": null,
    "lr_kernel_init": null, "lr_kernel_final": null,
    "checkpoint_every": 0, "probe_every": 0
  })"));
  trainer.merge_patch(Json::parse(patch));
  return trainer;
}

}  // namespace

const std::vector<std::string>& DeblurPresetNames() {
  static const std::vector<std::string> kNames = {"tiny", "quick", "paper"};
  return kNames;
}

DeblurTrainingOptions DeblurPreset(const std::string& name) {
  DeblurTrainingOptions o;
  o.ng.in_channels = 6;
  if (name == "tiny") {
    for (NafNetOptions* n : {&o.n0, &o.ng}) {
      n->width = 8;
      n->encoder_blocks = {1, 1, 1, 1};
      n->decoder_blocks = {1, 1, 1, 1};
      n->middle_blocks = 1;
    }
    o.n0_steps = 150;
    o.ng_steps = 150;
    o.batch_size = 4;
    o.crop_size = 48;
    // Short schedules want a higher peak than GoPro's 1e-3 (measured on tiny data: N0 / Ng(proxy)
    // 18.58 / 19.43 dB at 1e-3, 19.07 / 20.70 at 3e-3; blurry 17.59).
    o.lr = 3e-3;
    o.lr_floor = 1e-5;
    o.checkpoint_every = 50;
    o.log_every = 10;
    // Bootstrap radiance fields: the `wsnerf train --preset tiny` field at half its length.
    o.bootstrap_trainer = BootstrapFieldOf("tiny", R"({"iterations": 150})");
    return o;
  }
  if (name == "quick") {
    for (NafNetOptions* n : {&o.n0, &o.ng}) {
      n->width = 16;
      n->encoder_blocks = {1, 1, 1, 2};
      n->decoder_blocks = {1, 1, 1, 1};
      n->middle_blocks = 1;
    }
    // Measured on `wsnerf generate --preset quick` data (6 training scenes, 24 held-out views,
    // blurry 18.27 dB), N0 / Ng(proxy) validation PSNR: lr 1e-3 19.66 / 22.46, 2e-3 19.78 /
    // 22.95, 3e-3 19.83 / 23.15, 5e-3 19.82 / 23.26; no gradient clipping at 2e-3: 19.80 / 22.97;
    // 96-pixel crops at batch 2: 19.81 / 23.06; TLC at inference: +-0.003 dB. ~2.5 minutes.
    o.n0_steps = 400;
    o.ng_steps = 400;
    o.batch_size = 4;
    o.crop_size = 64;
    o.lr = 3e-3;
    o.lr_floor = 1e-5;
    o.checkpoint_every = 100;
    o.log_every = 20;
    // The `wsnerf train --preset quick` field at half its length.
    o.bootstrap_trainer = BootstrapFieldOf("quick", R"({"iterations": 300})");
    return o;
  }
  if (name == "paper") {
    // Official widths: N0 = NAFNet-GoPro-width32 (DeepDeblurRF's initial network); Ng at
    // width 32 as well (DeepDeblurRF's RF-guided nets are width 64: --set ng.width=64).
    // GoPro: 200k iterations at batch 32 of 256 crops over 2103 frames of 1280x720
    // (1.94 Gpx); the paper preset's 3 x 65 scenes x 25 training views of 600x400 (1.17 Gpx)
    // get the same number of passes: 200k x 1.17 / 1.94 = 120k iterations at batch 32.
    o.n0_steps = 120000;
    o.ng_steps = 120000;
    o.batch_size = 32;
    o.crop_size = 256;
    o.lr_floor = 1e-7;
    o.n0.tlc_train_size = 256;
    o.ng.tlc_train_size = 256;
    o.checkpoint_every = 2000;
    o.log_every = 100;
    o.progress_interval_s = 30;
    // Not the `wsnerf train --preset paper` field: the trainer's default field and sampling.
    o.bootstrap_trainer = Json::parse(R"({
      "iterations": 10000,
      "checkpoint_every": 0, "log_every": 100, "probe_every": 0
    })");
    return o;
  }
  std::string known;
  for (const std::string& n : DeblurPresetNames()) known += (known.empty() ? "" : ", ") + n;
  throw UserError("unknown train-deblur preset '" + name + "'; known presets: " + known);
}

}  // namespace wsnerf
