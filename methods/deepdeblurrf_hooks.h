#pragma once
// DeepDeblurRF's alternation as trainer hooks (SPEC 6 "Native baselines"): the radiance field is
// trained on the 2D estimates D with the guide loss only (C = 1, no reconstruction loss, no blur
// model); D = N0(B) at the start and D = Ng([B, S]) at the boundaries between the alternation
// cycles, optionally restarting the field at each boundary as the official code does.

#include <memory>

#include "core/json_config.h"
#include "engine/trainer/trainer_hooks.h"
#include "networks/guide_targets.h"

namespace wsnerf {

struct DeepDeblurRfOptions {
  GuideCycleOptions cycles;
  double guide_weight = 1.0;  // weight of L_guide = 0.8 L1 + 0.2 (1 - SSIM) against D
  void Check() const;
};
DeepDeblurRfOptions ReadDeepDeblurRfOptions(const Json& method_options, const std::string& context);
// The keys ReadDeepDeblurRfOptions reads (without "executors").
Json DeepDeblurRfOptionsToJson(const DeepDeblurRfOptions& options);

class DeepDeblurRfHooks : public TrainerHooks {
 public:
  // `executors_record` is what results.json says about the 2D networks.
  DeepDeblurRfHooks(const DeepDeblurRfOptions& options, std::unique_ptr<GuideTargets> targets,
                    Json executors_record);

  void OnStart(TrainerAccess& trainer) override;
  double ReconstructionWeight(int64_t) const override { return 0.0; }
  std::vector<LossTerm> ExtraLoss(const PatchBatch& batch, const PatchRenders& renders,
                                  int64_t step, TrainerAccess& trainer) override;
  std::vector<Schedule> Schedules() const override;
  std::map<std::string, double> OnSchedule(const std::string& name, int64_t completed_steps,
                                           TrainerAccess& trainer) override;
  std::map<std::string, double> Telemetry() const override;
  Json ResultsRecord() const override;
  std::map<std::string, at::Tensor> State() const override;
  void LoadState(const std::map<std::string, at::Tensor>& state) override;

 private:
  DeepDeblurRfOptions options_;
  std::unique_ptr<GuideTargets> targets_;
  Json executors_record_;
  std::vector<int64_t> boundaries_;
  int num_slots_ = 0;
  double last_guide_loss_ = 0;
  double last_refresh_change_ = 0;
};

}  // namespace wsnerf
