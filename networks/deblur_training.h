#pragma once
// `wsnerf train-deblur` (SPEC section 6, 2D executor): trains the single-image NAFNet N0 and the
// RF-guided NAFNet Ng ([blurry, render] in, residual on the blurry image, as DeepDeblurRF) on the
// generator's training scenes, DATA/<split>/train/sceneNNN/ (blur/ + images_test/), of every
// split that has them. NAFNet's GoPro recipe: PSNR loss (PSNRLoss: (10/ln10) mean log(MSE+1e-8)),
// AdamW (lr 1e-3, wd 1e-3, betas 0.9/0.9), cosine schedule to a floor, gradient norm clipped
// at 0.01 (image_restoration_model.py, use_grad_clip), random square crops, flips and 90-degree
// rotations; our schedule lengths are sized for CPUs (presets).
//
// Ng's render input during training:
//   "proxy" (default): a degraded copy of the sharp GT, standing in for a radiance-field render
//     (random Gaussian blur, a smooth sub-pixel warp plus a global shift, a small colour gain,
//     Gaussian noise), drawn afresh for every crop;
//   "bootstrap": renders of radiance fields fitted to N0's outputs (DeepDeblurRF's procedure):
//     one wsnerf::Trainer run per training scene whose targets are N0(B_j); its renders of the
//     training views are Ng's fixed render inputs. Costs one short radiance-field fit plus 29
//     full-view renders per scene (timings.bootstrap_seconds; measured ~60 s per tiny scene on 2
//     busy cores, most of it rendering). At tiny scale the renders are worse than the blurry
//     input (14-16 dB vs 17.8), which is why "proxy" is the default.
//
// Validation: every `validation_every`-th training view of each training scene (positions
// validation_every-1, 2*validation_every-1, ... in sorted order of its training views) is held
// out from both networks; the generator's test scenes are never read.
//
// Run folder OUT/: config.json (resolved, with config_hash), checkpoints/{n0,ng}.pt (resume
// after a kill gives the same result: each step's crops and noise are a function of (seed,
// stage, step)), telemetry.jsonl, log.txt, n0.safetensors, ng.safetensors (official NAFNet key
// names), bootstrap/ (cached renders), and results.json written last and atomically. A folder
// whose results.json has the same config hash is done (a re-run is a no-op); a folder with a
// different config is refused unless `overwrite` (core/run_folder.h).
//
// The implementation, by concern: deblur_options.cc, deblur_presets.cc, deblur_data,
// deblur_augment, proxy_degradation, deblur_stage_trainer, deblur_bootstrap, deblur_validation;
// deblur_training.cc runs the session.

#include <cstdint>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "networks/nafnet.h"
#include "networks/proxy_degradation.h"  // ProxyRenderOptions, ProxyRender

namespace wsnerf {

// Ng's render input during training (see the top of this file): "proxy" or "bootstrap".
enum class RenderInput { kProxy, kBootstrap };
WSNERF_ENUM_NAMES(RenderInput, {
    {RenderInput::kProxy, "proxy"}, {RenderInput::kBootstrap, "bootstrap"}})
// UserError naming `context` for any other name.
RenderInput ParseRenderInput(const std::string& name, const std::string& context = "render_input");
const char* RenderInputName(RenderInput input);

struct DeblurTrainingOptions {
  NafNetOptions n0;  // in_channels must be 3
  NafNetOptions ng;  // in_channels must be 6
  // Optimizer steps of each network.
  int64_t n0_steps = 200;
  int64_t ng_steps = 200;
  // Crops per step and their side (square, a multiple of the networks' padding multiple).
  int batch_size = 4;
  int crop_size = 64;
  // AdamW and the cosine schedule lr(t) = floor + (lr - floor)(1 + cos(pi t / T)) / 2.
  double lr = 1e-3;
  double lr_floor = 1e-7;
  double weight_decay = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.9;
  // Global gradient-norm clip (0 = off); NAFNet clips at 0.01.
  double grad_clip_norm = 0.01;
  // Random horizontal/vertical flips and 90-degree rotations of the crops.
  bool augment = true;
  // Hold out every k-th training view of each scene (>= 2).
  int validation_every = 7;
  RenderInput render_input = RenderInput::kProxy;
  ProxyRenderOptions proxy;
  // For "bootstrap": the radiance-field trainer options (engine/trainer/train_options.h JSON,
  // merged over the defaults).
  Json bootstrap_trainer = Json::object();
  // Checkpoint every N steps of a stage (0 = only at the end of the stage).
  int64_t checkpoint_every = 100;
  // Telemetry line every N steps.
  int64_t log_every = 10;
  // Progress line at most every this many seconds when stdout is not a terminal.
  double progress_interval_s = 5.0;
  // "cpu" or "cuda".
  std::string device = "cpu";
  void Check() const;
};

Json DeblurTrainingOptionsToJson(const DeblurTrainingOptions& options);
void ReadDeblurTrainingOptions(const Json& json, const std::string& context,
                               DeblurTrainingOptions* options);
// Presets: tiny (CI), quick (the main job's 2D networks), paper (official widths).
const std::vector<std::string>& DeblurPresetNames();
DeblurTrainingOptions DeblurPreset(const std::string& name);  // UserError for unknown names

struct TrainDeblurRequest {
  std::string data_dir;  // `wsnerf generate` output
  std::string out_dir;   // run folder
  std::string preset = "tiny";
  std::vector<std::string> overrides;  // "key=value" over the preset (e.g. n0_steps=50,
                                       // n0.width=16, proxy.noise_std_max=0)
  std::string render_input;            // "" = the preset's (proxy)
  uint64_t seed = 0;
  bool overwrite = false;  // discard a folder holding another config
  int threads = 0;         // recorded in the environment block
  // Testing: end the session after this many optimizer steps (both stages counted), without a
  // final checkpoint or results, as a kill would (-1 = run to the end).
  int64_t stop_after_steps = -1;
  void Check() const;
};

// The scenes train-deblur uses: DATA/<split>/train/<scene>/ with blur/ and images_test/, in
// sorted order of split and scene. UserError naming DATA when there is none.
std::vector<std::string> FindDeblurTrainingScenes(const std::string& data_dir);

// Resolved config.json content (with "config_hash").
Json ResolveDeblurConfig(const TrainDeblurRequest& request);

struct TrainDeblurOutcome {
  bool skipped = false;   // results.json with the same hash existed
  bool finished = false;  // false when stop_after_steps ended the session early
  std::string results_path;
  Json results;
};
TrainDeblurOutcome TrainDeblur(const TrainDeblurRequest& request);

struct DeblurExecutors {
  NafNet n0{nullptr};
  NafNet ng{nullptr};
  Json record;
};
// Loads n0/ng from a finished train-deblur folder (UserError naming the folder when it is not
// finished). record: folder, config hash, sha256 of both files.
DeblurExecutors LoadDeblurExecutors(const std::string& folder);

// NAFNet's PSNRLoss on NCHW batches: (10 / ln 10) * mean_n log(mean_chw (pred - gt)^2 + 1e-8).
at::Tensor PsnrLoss(const at::Tensor& pred, const at::Tensor& gt);

}  // namespace wsnerf
