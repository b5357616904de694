#include "methods/deepdeblurrf_hooks.h"

#include <algorithm>

#include "core/error.h"
#include "networks/ssim_loss.h"

namespace wsnerf {

void DeepDeblurRfOptions::Check() const {
  cycles.Check();
  WSNERF_USER_CHECK(guide_weight > 0, "deepdeblurrf guide_weight must be > 0");
}

DeepDeblurRfOptions ReadDeepDeblurRfOptions(const Json& method_options, const std::string& context) {
  DeepDeblurRfOptions o;
  JsonObjectReader r(method_options, context);
  r.Skip("executors");
  ReadGuideCycleOptions(r.Child("cycles"), &o.cycles);
  r.Read("guide_weight", &o.guide_weight);
  r.Finish();
  o.Check();
  return o;
}

Json DeepDeblurRfOptionsToJson(const DeepDeblurRfOptions& options) {
  return {{"cycles", GuideCycleOptionsToJson(options.cycles)},
          {"guide_weight", options.guide_weight}};
}

DeepDeblurRfHooks::DeepDeblurRfHooks(const DeepDeblurRfOptions& options,
                                     std::unique_ptr<GuideTargets> targets, Json executors_record)
    : options_(options), targets_(std::move(targets)), executors_record_(std::move(executors_record)) {
  options_.Check();
}

void DeepDeblurRfHooks::OnStart(TrainerAccess& trainer) {
  num_slots_ = static_cast<int>(trainer.train_views().size());
  boundaries_ = CycleBoundaries(options_.cycles, trainer.total_steps());
  targets_->Initialize(trainer);  // no-op after a resume restored D
}

std::vector<LossTerm> DeepDeblurRfHooks::ExtraLoss(const PatchBatch& batch,
                                                   const PatchRenders& renders, int64_t,
                                                   TrainerAccess&) {
  at::Tensor guide =
      renders.scatter == nullptr
          ? GuideLoss(renders.sharp, targets_->Patches(batch))
          : GuideLossWithScatter(renders.sharp, targets_->Patches(batch), renders.scatter_sharp,
                                 targets_->Patches(*renders.scatter));
  last_guide_loss_ = guide.item<double>();
  return {{"loss_guide", options_.guide_weight * guide}};
}

std::vector<TrainerHooks::Schedule> DeepDeblurRfHooks::Schedules() const {
  // boundaries_ is known only after OnStart; the trainer asks for the schedules after it.
  return {{"refresh", BoundaryPeriod(boundaries_)}};
}

std::map<std::string, double> DeepDeblurRfHooks::OnSchedule(const std::string& name,
                                                            int64_t completed_steps,
                                                            TrainerAccess& trainer) {
  if (name != "refresh" ||
      !std::binary_search(boundaries_.begin(), boundaries_.end(), completed_steps)) {
    return {};
  }
  last_refresh_change_ = targets_->Refresh(trainer);
  if (options_.cycles.restart_field) trainer.ResetField(targets_->refreshes());
  return {{"refresh_cycle", static_cast<double>(targets_->refreshes())},
          {"refresh_d_change", last_refresh_change_}};
}

std::map<std::string, double> DeepDeblurRfHooks::Telemetry() const {
  return {{"guide_refreshes", static_cast<double>(targets_->refreshes())}};
}

Json DeepDeblurRfHooks::ResultsRecord() const {
  Json boundaries = boundaries_;
  return {{"executors", executors_record_},
          {"guide",
           {{"cycles", GuideCycleOptionsToJson(options_.cycles)},
            {"refresh_steps", boundaries},
            {"refreshes_done", targets_->refreshes()},
            {"loss", "0.8 L1 + 0.2 (1 - SSIM); L1 also over the scatter patches, if any"},
            {"ssim", {{"window", SsimLossOptions().window_size},
                      {"sigma", SsimLossOptions().sigma},
                      {"valid_windows_only", true}}}}}};
}

std::map<std::string, at::Tensor> DeepDeblurRfHooks::State() const {
  std::map<std::string, at::Tensor> state;
  if (targets_->initialized()) targets_->AppendState("guide.", &state);
  return state;
}

void DeepDeblurRfHooks::LoadState(const std::map<std::string, at::Tensor>& state) {
  int slots = 0;
  while (state.count("guide.d." + std::to_string(slots))) ++slots;
  WSNERF_USER_CHECK(slots > 0, "checkpoint lacks the deepdeblurrf guide images (guide.d.0)");
  targets_->LoadState("guide.", state, slots);
}

}  // namespace wsnerf
