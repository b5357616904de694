#pragma once
// The WS-NeRF world-state controller as trainer hooks (SPEC 6, paper section III). Every
// `control_every` iterations it observes a probe crop of a training view (the 2D estimate D and
// the sharp render S through the frozen DINOv2 and the physical stream, or only their MSE in the
// no-world-state ablation), advances the Mamba memory and the gate to H_t, reads the routing W_t,
// the confidence C_t and the mask offset from the heads, scores fixed probe views with a
// no-reference quality Q for the reward R_t = Q_t - Q_{t-1}, updates its own networks online
// against pseudo-targets (own Adam; no gradient from the radiance-field loss), and runs the
// damping. Between control steps the held W, C, offset and damping flag shape every batch's
// guide I_guide = sum_k W_k [M E_k + (1 - M) D] and the compound loss
// L = L_recon + alpha (1 - I_damp) C_t L_guide + gamma L_reg (L_recon and gamma L_reg are the
// trainer's: blur model on, trajectory regularisation weight). D comes from the 2D executors
// and is refreshed like DeepDeblurRF's (guide_targets.h).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "engine/trainer/trainer_hooks.h"
#include "metrics/probe_quality.h"
#include "networks/guide_targets.h"
#include "ws_nerf/controller_parts.h"
#include "ws_nerf/damping.h"
#include "ws_nerf/temporal_memory.h"

namespace torch::optim {
class Adam;
}

namespace wsnerf {

class FrozenDinov2;

enum class WsNerfVariant { kFull, kNoWorldState, kNoMamba, kNoFusion };
WSNERF_ENUM_NAMES(WsNerfVariant, {
    {WsNerfVariant::kFull, "full"}, {WsNerfVariant::kNoWorldState, "no-world-state"},
    {WsNerfVariant::kNoMamba, "no-mamba"}, {WsNerfVariant::kNoFusion, "no-fusion"}})
std::string WsNerfVariantName(WsNerfVariant variant);
WsNerfVariant ParseWsNerfVariant(const std::string& name);  // UserError listing the names

struct WsNerfOptions {
  WsNerfVariant variant = WsNerfVariant::kFull;
  int64_t control_every = 25;    // iterations between control steps (the paper's t)
  // Weight of the guide term (the paper gives none). L_guide (L1 + SSIM, ~0.03-0.05 late in a
  // quick run) is an order of magnitude above L_recon (an MSE, ~0.005): alpha 0.1 puts the two
  // on one scale. Measured on the quick motion scene, seed 0: alpha 1 gave 19.64 dB (the field
  // followed D), alpha 0.1 20.10 dB.
  double alpha = 0.1;
  double temperature = 1.0;      // routing softmax temperature tau
  double expert_sigma = 1.5;     // Gaussian sigma of E3's low/high-pass split (pixels)
  int probe_crop = 112;          // probe crop side (a multiple of 14; shrunk to fit the image)
  int probe_crops = 4;           // size of the fixed rotating set of probe crops
  int reward_views = 4;          // fixed training views scored by Q for the reward
  // Side of the centred crop of each reward view that Q scores, as a fraction of the view's
  // sides (rounded down to whole NIQE blocks); 1 = the whole view. The reward renders were most
  // of the hooks' time (0.55 of 0.7 s per control step in the main job).
  double reward_crop = 1.0;
  double learning_rate = 6e-4;   // Adam of the controller's networks
  std::string dinov2_weights;    // file; "" = models dir's dinov2_vits14.safetensors or random-init
  // Q: -NIQE pooled over the reward views, with the pristine model fitted at 32-pixel blocks on
  // the training scenes (reward_model.h; niqe_model "" = the executors folder's model).
  ProbeQualityOptions reward = [] {
    ProbeQualityOptions o;
    o.niqe_block_size = 32;
    return o;
  }();
  OnlineUpdateOptions update;
  DampingOptions damping;
  TemporalMemoryOptions memory;
  GuideCycleOptions cycles;      // D refreshes (as deepdeblurrf)
  // A refresh of D that falls while damped waits for the control step that ends the damping.
  // While damped the guide term is 0, so the field never sees D: the refresh (a render of every
  // training view and Ng on each) would only move the controller's probe observations. Measured
  // in the main job (2385a6d): ws-nerf damped from step 200 of 600 skipped 3 of its 4 refreshes.
  bool defer_refresh_while_damped = true;
  void Check() const;
};
// Reads method_options (keys as in WsNerfOptionsToJson); unknown keys are errors.
WsNerfOptions ReadWsNerfOptions(const Json& method_options, const std::string& context);
Json WsNerfOptionsToJson(const WsNerfOptions& options);

// The centred part of a width x height reward view that Q scores: `crop` of each side, rounded
// down to whole blocks of `block` pixels (at least one block, at most the view); crop 1 gives
// the whole view. {x0, y0, w, h}.
std::array<int, 4> RewardCropRect(int width, int height, double crop, int block);

// The controller's trainable networks (one module, one Adam).
class ControllerNetwork : public torch::nn::Module {
 public:
  ControllerNetwork(const WsNerfOptions& options, int semantic_dim);
  std::shared_ptr<PhysicalStream> physical;
  std::shared_ptr<ObserverMlp> observer;
  TemporalMemory memory{nullptr};
  std::shared_ptr<ControllerHeads> heads;
  std::shared_ptr<TextureMaskNet> mask;
};

class WsNerfController : public TrainerHooks {
 public:
  WsNerfController(const WsNerfOptions& options, std::unique_ptr<GuideTargets> targets,
                   Json executors_record, const std::string& models_dir, uint64_t seed);
  ~WsNerfController() override;

  void OnStart(TrainerAccess& trainer) override;
  std::vector<LossTerm> ExtraLoss(const PatchBatch& batch, const PatchRenders& renders,
                                  int64_t step, TrainerAccess& trainer) override;
  std::vector<Schedule> Schedules() const override;
  std::map<std::string, double> OnSchedule(const std::string& name, int64_t completed_steps,
                                           TrainerAccess& trainer) override;
  std::map<std::string, double> Telemetry() const override;
  Json ResultsRecord() const override;
  std::map<std::string, at::Tensor> State() const override;
  void LoadState(const std::map<std::string, at::Tensor>& state) override;

  // The held controller outputs (tests).
  double confidence() const { return confidence_; }
  bool damped() const { return damped_; }
  const at::Tensor& routing() const { return routing_; }
  const ControllerNetwork& network() const { return *network_; }

 private:
  struct Crop {
    int slot, x0, y0, side;
  };
  std::map<std::string, double> ControlStep(TrainerAccess& trainer, int64_t step);
  at::Tensor Observe(const at::Tensor& d, const at::Tensor& s, PhysicalFeatures* physical);
  double ScoreRewardViews(TrainerAccess& trainer) const;
  std::map<std::string, double> RefreshGuide(TrainerAccess& trainer);
  void ChooseProbes(TrainerAccess& trainer);

  WsNerfOptions options_;
  std::unique_ptr<GuideTargets> targets_;
  Json executors_record_;
  uint64_t seed_;
  std::unique_ptr<FrozenDinov2> dinov2_;
  std::unique_ptr<ProbeQuality> quality_;
  std::shared_ptr<ControllerNetwork> network_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  Damping damping_;
  std::vector<Crop> probes_;
  std::vector<int> reward_slots_;
  std::array<int, 4> reward_rect_{};  // {x0, y0, w, h} of each reward view that Q scores
  std::vector<int64_t> boundaries_;
  int num_experts_ = 3;
  // Held between control steps (checkpointed).
  int64_t control_steps_ = 0;
  bool has_previous_ = false;
  double previous_quality_ = 0;
  double previous_confidence_ = 0;   // raw head output C_{t-1}
  at::Tensor previous_routing_;      // raw W_{t-1}
  double confidence_ = 1.0;          // C_t used by the loss (after damping)
  at::Tensor routing_;               // W_t used by the guide (after damping)
  double offset_ = 0;
  bool damped_ = false;
  bool refresh_pending_ = false;     // a boundary passed while damped (defer_refresh_while_damped)
  int64_t refreshes_deferred_ = 0;   // boundaries that found the controller damped
  // Telemetry of the latest control step and batch.
  std::map<std::string, double> last_control_;
  bool guide_computed_ = false;     // the last batch's guide term had a nonzero weight
  double last_guide_loss_ = 0;
  double last_mask_mean_ = 0;
};

}  // namespace wsnerf
