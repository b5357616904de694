#include "ws_nerf/ws_nerf_controller.h"

#include <torch/optim/adam.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include "core/error.h"
#include "core/image.h"
#include "core/image_io.h"
#include "core/weights.h"
#include "engine/trainer/checkpoint.h"
#include "networks/dinov2.h"
#include "networks/ssim_loss.h"

namespace wsnerf {
namespace {

constexpr int kSemanticDim = 384 + 1;  // ViT-S/14 mean patch-token difference + CLS distance

Json DampingOptionsToJson(const DampingOptions& o) {
  return {{"beta", o.beta},
          {"epsilon", o.epsilon},
          {"variance_window", o.variance_window},
          {"delta", o.delta},
          {"warmup_fraction", o.warmup_fraction},
          {"decay_rate", o.decay_rate},
          {"recovery_rate", o.recovery_rate},
          {"routing_rate", o.routing_rate}};
}

void ReadDampingOptions(JsonObjectReader r, DampingOptions* o) {
  r.Read("beta", &o->beta);
  r.Read("epsilon", &o->epsilon);
  r.Read("variance_window", &o->variance_window);
  r.Read("delta", &o->delta);
  r.Read("warmup_fraction", &o->warmup_fraction);
  r.Read("decay_rate", &o->decay_rate);
  r.Read("recovery_rate", &o->recovery_rate);
  r.Read("routing_rate", &o->routing_rate);
  r.Finish();
}

}  // namespace

std::string WsNerfVariantName(WsNerfVariant variant) {
  return EnumName(variant);
}

WsNerfVariant ParseWsNerfVariant(const std::string& name) {
  return ParseEnum<WsNerfVariant>(name, "ws-nerf variant");
}

void WsNerfOptions::Check() const {
  WSNERF_USER_CHECK(control_every >= 1, "ws-nerf control_every must be >= 1");
  WSNERF_USER_CHECK(alpha >= 0, "ws-nerf alpha must be >= 0");
  WSNERF_USER_CHECK(temperature > 0, "ws-nerf temperature must be > 0");
  WSNERF_USER_CHECK(expert_sigma > 0, "ws-nerf expert_sigma must be > 0");
  WSNERF_USER_CHECK(probe_crop >= 14 && probe_crop % 14 == 0,
                    "ws-nerf probe_crop must be a positive multiple of 14 (DINOv2 patches), got ",
                    probe_crop);
  WSNERF_USER_CHECK(probe_crops >= 1, "ws-nerf probe_crops must be >= 1");
  WSNERF_USER_CHECK(reward_views >= 1, "ws-nerf reward_views must be >= 1");
  WSNERF_USER_CHECK(reward_crop > 0 && reward_crop <= 1, "ws-nerf reward_crop must be in (0, 1], got ",
                    reward_crop);
  WSNERF_USER_CHECK(learning_rate > 0, "ws-nerf learning_rate must be > 0");
  reward.Check();
  update.Check();
  damping.Check();
  memory.Check();
  cycles.Check();
}

Json WsNerfOptionsToJson(const WsNerfOptions& o) {
  return {{"variant", WsNerfVariantName(o.variant)},
          {"control_every", o.control_every},
          {"alpha", o.alpha},
          {"temperature", o.temperature},
          {"expert_sigma", o.expert_sigma},
          {"probe_crop", o.probe_crop},
          {"probe_crops", o.probe_crops},
          {"reward_views", o.reward_views},
          {"reward_crop", o.reward_crop},
          {"learning_rate", o.learning_rate},
          {"dinov2_weights", o.dinov2_weights},
          {"reward", {{"scorer", o.reward.scorer},
                      {"niqe_model", o.reward.niqe_model},
                      {"niqe_block_size", o.reward.niqe_block_size}}},
          {"update", {{"eta_up", o.update.eta_up},
                      {"kappa", o.update.kappa},
                      {"rho", o.update.rho},
                      {"mask_weight", o.update.mask_weight}}},
          {"damping", DampingOptionsToJson(o.damping)},
          {"memory", {{"window", o.memory.window}, {"use_mamba", o.memory.use_mamba}}},
          {"cycles", GuideCycleOptionsToJson(o.cycles)},
          {"defer_refresh_while_damped", o.defer_refresh_while_damped}};
}

WsNerfOptions ReadWsNerfOptions(const Json& method_options, const std::string& context) {
  WsNerfOptions o;
  JsonObjectReader r(method_options, context);
  r.Skip("executors");
  std::string variant = WsNerfVariantName(o.variant);
  r.Read("variant", &variant);
  o.variant = ParseWsNerfVariant(variant);
  r.Read("control_every", &o.control_every);
  r.Read("alpha", &o.alpha);
  r.Read("temperature", &o.temperature);
  r.Read("expert_sigma", &o.expert_sigma);
  r.Read("probe_crop", &o.probe_crop);
  r.Read("probe_crops", &o.probe_crops);
  r.Read("reward_views", &o.reward_views);
  r.Read("reward_crop", &o.reward_crop);
  r.Read("learning_rate", &o.learning_rate);
  r.Read("dinov2_weights", &o.dinov2_weights);
  {
    JsonObjectReader q = r.Child("reward");
    q.Read("scorer", &o.reward.scorer);
    q.Read("niqe_model", &o.reward.niqe_model);
    q.Read("niqe_block_size", &o.reward.niqe_block_size);
    q.Finish();
  }
  {
    JsonObjectReader u = r.Child("update");
    u.Read("eta_up", &o.update.eta_up);
    u.Read("kappa", &o.update.kappa);
    u.Read("rho", &o.update.rho);
    u.Read("mask_weight", &o.update.mask_weight);
    u.Finish();
  }
  ReadDampingOptions(r.Child("damping"), &o.damping);
  {
    JsonObjectReader m = r.Child("memory");
    m.Read("window", &o.memory.window);
    m.Read("use_mamba", &o.memory.use_mamba);
    m.Finish();
  }
  ReadGuideCycleOptions(r.Child("cycles"), &o.cycles);
  r.Read("defer_refresh_while_damped", &o.defer_refresh_while_damped);
  r.Finish();
  // The ablations are defined by the variant (SPEC 6 "Ablations"), not by loose switches.
  if (o.variant == WsNerfVariant::kNoMamba) o.memory.use_mamba = false;
  o.Check();
  return o;
}

std::array<int, 4> RewardCropRect(int width, int height, double crop, int block) {
  WSNERF_CHECK(width >= 1 && height >= 1 && crop > 0 && crop <= 1 && block >= 1,
               "RewardCropRect: bad arguments");
  if (crop >= 1) return {0, 0, width, height};
  auto side = [&](int full) {
    const int wanted = static_cast<int>(std::floor(crop * full));
    return std::min(full, std::max(block, wanted / block * block));
  };
  const int w = side(width), h = side(height);
  return {(width - w) / 2, (height - h) / 2, w, h};
}

ControllerNetwork::ControllerNetwork(const WsNerfOptions& options, int semantic_dim) {
  physical = register_module("physical", std::make_shared<PhysicalStream>());
  ObserverMlpOptions observer_options;
  observer_options.in_dim = options.variant == WsNerfVariant::kNoWorldState
                                ? 2
                                : semantic_dim + physical->options().FeatureDim();
  observer_options.out_dim = options.memory.dim;
  observer = register_module("observer", std::make_shared<ObserverMlp>(observer_options));
  memory = register_module("memory", TemporalMemory(options.memory));
  ControllerHeadsOptions heads_options;
  heads_options.dim = options.memory.dim;
  heads_options.num_experts = options.variant == WsNerfVariant::kNoFusion ? 1 : 3;
  heads_options.temperature = options.temperature;
  heads = register_module("heads", std::make_shared<ControllerHeads>(heads_options));
  mask = register_module("mask", std::make_shared<TextureMaskNet>());
}

WsNerfController::WsNerfController(const WsNerfOptions& options,
                                   std::unique_ptr<GuideTargets> targets, Json executors_record,
                                   const std::string& models_dir, uint64_t seed)
    : options_(options), targets_(std::move(targets)),
      executors_record_(std::move(executors_record)), seed_(seed), damping_(options.damping) {
  options_.Check();
  num_experts_ = options_.variant == WsNerfVariant::kNoFusion ? 1 : 3;
  std::string dinov2 = options_.dinov2_weights;
  if (dinov2.empty()) {
    if (auto found = FindWeightFile(models_dir, "dinov2_vits14.safetensors")) dinov2 = *found;
  }
  if (options_.variant != WsNerfVariant::kNoWorldState) {
    dinov2_ = std::make_unique<FrozenDinov2>(dinov2, seed_ ^ 0x64696e6fULL);
  }
  ProbeQualityOptions reward = options_.reward;
  if (reward.models_dir.empty()) reward.models_dir = models_dir;
  quality_ = std::make_unique<ProbeQuality>(reward);
  // The controller's initialisation is seeded on its own so that it does not depend on what
  // ran before (the trainer reseeds the global generator for the field afterwards).
  at::manual_seed(static_cast<int64_t>(seed_ ^ 0x63746c72ULL));
  network_ = std::make_shared<ControllerNetwork>(options_, kSemanticDim);
  optimizer_ = std::make_unique<torch::optim::Adam>(
      network_->parameters(), torch::optim::AdamOptions(options_.learning_rate));
  routing_ = at::full({1, num_experts_}, 1.0 / num_experts_, at::kFloat);
  routing_.select(1, kConservativeExpert).fill_(1.0);
  routing_ = routing_ / routing_.sum();
  previous_routing_ = routing_.clone();
}

WsNerfController::~WsNerfController() = default;

void WsNerfController::ChooseProbes(TrainerAccess& trainer) {
  const int slots = static_cast<int>(trainer.train_views().size());
  const Camera& camera = trainer.scene().views[trainer.train_views()[0]].camera;
  const int fit = 14 * (std::min(camera.width, camera.height) / 14);
  WSNERF_USER_CHECK(fit >= 14, "ws-nerf: images of ", camera.width, "x", camera.height,
                    " are smaller than one 14-pixel DINOv2 patch");
  const int side = std::min(options_.probe_crop, fit);
  std::mt19937_64 rng(seed_ ^ 0x70726f62ULL);
  probes_.clear();
  for (int k = 0; k < options_.probe_crops; ++k) {
    Crop c;
    c.slot = static_cast<int>(rng() % slots);
    c.x0 = static_cast<int>(rng() % (camera.width - side + 1));
    c.y0 = static_cast<int>(rng() % (camera.height - side + 1));
    c.side = side;
    probes_.push_back(c);
  }
  // Reward views: evenly spread fixed training views, scored whole (NIQE needs several blocks).
  reward_slots_.clear();
  const int n = std::min(options_.reward_views, slots);
  for (int k = 0; k < n; ++k) reward_slots_.push_back(k * slots / n);
  // Whole NIQE blocks only: pixels past the last block would be rendered for nothing.
  const int block = options_.reward.scorer == "niqe" ? options_.reward.niqe_block_size : 1;
  reward_rect_ = RewardCropRect(camera.width, camera.height, options_.reward_crop, block);
}

void WsNerfController::OnStart(TrainerAccess& trainer) {
  boundaries_ = CycleBoundaries(options_.cycles, trainer.total_steps());
  targets_->Initialize(trainer);
  ChooseProbes(trainer);
  if (control_steps_ == 0) last_control_ = ControlStep(trainer, trainer.step());
}

at::Tensor WsNerfController::Observe(const at::Tensor& d, const at::Tensor& s,
                                     PhysicalFeatures* physical) {
  *physical = network_->physical->Forward(d, s);
  if (options_.variant == WsNerfVariant::kNoWorldState) {
    return network_->observer->Forward(MseObservation(d, s));
  }
  const Dinov2Tokens tokens = dinov2_->Encode(at::cat({d, s}, 0));
  at::Tensor semantic =
      SemanticDelta(tokens.cls.slice(0, 0, 1), tokens.cls.slice(0, 1, 2),
                    tokens.patches.slice(0, 0, 1), tokens.patches.slice(0, 1, 2));
  return network_->observer->Forward(at::cat({semantic, physical->features}, 1));
}

double WsNerfController::ScoreRewardViews(TrainerAccess& trainer) const {
  std::vector<at::Tensor> images;
  const auto [x0, y0, w, h] = reward_rect_;
  for (int slot : reward_slots_) {
    images.push_back(ToSrgb(trainer.RenderTrainCrop(slot, x0, y0, w, h)).data);
  }
  return quality_->Score(images);
}

namespace {

// Seconds since `start`, and restarts it: the parts of a control step in its telemetry.
double Lap(std::chrono::steady_clock::time_point* start) {
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - *start).count();
  *start = now;
  return seconds;
}

}  // namespace

std::map<std::string, double> WsNerfController::ControlStep(TrainerAccess& trainer, int64_t step) {
  auto clock = std::chrono::steady_clock::now();
  std::map<std::string, double> out;
  const Crop& crop = probes_[control_steps_ % probes_.size()];
  const at::Tensor s =
      ToNchw(ToSrgb(trainer.RenderTrainCrop(crop.slot, crop.x0, crop.y0, crop.side, crop.side)).data);
  const at::Tensor d = ToNchw(targets_->Crop(crop.slot, crop.x0, crop.y0, crop.side, crop.side));

  PhysicalFeatures physical;
  const at::Tensor observation = Observe(d, s, &physical);
  const at::Tensor h = network_->memory->Update(observation);
  const at::Tensor w = network_->heads->Route(h);         // [1,K]
  const at::Tensor c = network_->heads->Confidence(h);    // [1]
  const at::Tensor offset = network_->heads->Offset(h);   // [1]
  out["ctrl_seconds_observe"] = Lap(&clock);

  const double quality = ScoreRewardViews(trainer);
  const double reward = has_previous_ ? quality - previous_quality_ : 0.0;
  out["ctrl_seconds_reward"] = Lap(&clock);
  if (has_previous_) {
    // Pseudo-targets from the previous outputs and the reward they earned (SPEC 6).
    const double c_star =
        ConfidenceTarget(reward, previous_confidence_, options_.update.eta_up, options_.update.kappa);
    const at::Tensor w_star = RoutingTarget(reward, previous_routing_, options_.update.rho,
                                            options_.update.conservative_index);
    const at::Tensor m_star = MaskTarget(physical.delta_grad);
    const bool with_mask = options_.variant != WsNerfVariant::kNoFusion;
    const at::Tensor m = with_mask ? network_->mask->Forward(d, s, offset) : m_star;
    ControllerLossTerms terms =
        ControllerLoss(c, at::full_like(c, c_star), w, w_star, m, m_star,
                       with_mask ? options_.update.mask_weight : 0.0);
    optimizer_->zero_grad();
    terms.total.backward();
    optimizer_->step();
    out["ctrl_loss"] = terms.total.item<double>();
    out["ctrl_loss_confidence"] = terms.confidence.item<double>();
    out["ctrl_loss_routing"] = terms.routing.item<double>();
    if (with_mask) {
      out["ctrl_loss_mask"] = terms.mask.item<double>();
      out["ctrl_mask_mean"] = m.mean().item<double>();
    }
    out["ctrl_confidence_target"] = c_star;
  }
  // The first control step has no reward yet (no previous Q): it must not seed the EMA.
  if (has_previous_) damped_ = damping_.Update(reward, step, trainer.total_steps());
  const double c_raw = c.item<double>();
  confidence_ = damping_.Confidence(c_raw);
  routing_ = damping_.Routing(w.detach()).to(at::kFloat).reshape({1, num_experts_});
  offset_ = offset.item<double>();
  previous_quality_ = quality;
  previous_confidence_ = c_raw;
  previous_routing_ = w.detach().clone();
  has_previous_ = true;
  ++control_steps_;
  out["ctrl_seconds_update"] = Lap(&clock);
  if (refresh_pending_ && !damped_) {
    for (const auto& [k, v] : RefreshGuide(trainer)) out[k] = v;
  }

  out["ctrl_quality"] = quality;
  out["ctrl_reward"] = reward;
  out["ctrl_reward_ema"] = damping_.rbar();
  out["ctrl_reward_var"] = damping_.variance();
  out["ctrl_damp"] = damped_ ? 1.0 : 0.0;
  out["ctrl_confidence"] = confidence_;
  out["ctrl_confidence_raw"] = c_raw;
  out["ctrl_offset"] = offset_;
  out["ctrl_obs_norm"] = observation.norm().item<double>();
  out["ctrl_gate_mean"] = network_->memory->last_gate_mean();
  out["ctrl_probe_crop"] = static_cast<double>(crop.slot);
  for (int k = 0; k < num_experts_; ++k) {
    out["ctrl_route_" + std::to_string(k + 1)] = routing_[0][k].item<double>();
  }
  return out;
}

std::vector<LossTerm> WsNerfController::ExtraLoss(const PatchBatch& batch,
                                                  const PatchRenders& renders, int64_t,
                                                  TrainerAccess&) {
  const double weight = options_.alpha * (damped_ ? 0.0 : 1.0) * confidence_;
  guide_computed_ = weight != 0.0;
  if (!guide_computed_) {
    // The term is 0 whatever the guide: building it (mask net, experts, SSIM) would change no
    // bit of the field's gradient, only cost time (in the main job damping starts at step
    // 125-200 of 600, so this skips most batches' guide).
    return {{"loss_guide", at::zeros({}, renders.sharp.options().requires_grad(false))}};
  }
  at::Tensor guide;
  {
    at::NoGradGuard no_grad;  // the radiance-field loss never reaches the controller
    const at::Tensor d = targets_->Patches(batch);
    if (options_.variant == WsNerfVariant::kNoFusion) {
      guide = d;  // K = 1, no mask: I_guide = D
    } else {
      PatchGuide pg = GuideForPatches(*network_->mask, routing_, at::full({1}, offset_, at::kFloat),
                                      d, renders.sharp.detach(), options_.expert_sigma);
      guide = pg.guide;
      last_mask_mean_ = pg.mask.mean().item<double>();
    }
  }
  // Scatter pixels have no patch around them for the texture mask and the experts' filters, so
  // their guide is D, the one expert that needs no neighbourhood (as I_guide of no-fusion).
  at::Tensor loss =
      renders.scatter == nullptr
          ? GuideLoss(renders.sharp, guide)
          : GuideLossWithScatter(renders.sharp, guide, renders.scatter_sharp,
                                 targets_->Patches(*renders.scatter));
  last_guide_loss_ = loss.item<double>();
  return {{"loss_guide", weight * loss}};
}

std::vector<TrainerHooks::Schedule> WsNerfController::Schedules() const {
  return {{"control", options_.control_every}, {"refresh", BoundaryPeriod(boundaries_)}};
}

std::map<std::string, double> WsNerfController::OnSchedule(const std::string& name,
                                                           int64_t completed_steps,
                                                           TrainerAccess& trainer) {
  if (name == "control") {
    last_control_ = ControlStep(trainer, completed_steps);
    return last_control_;
  }
  if (name == "refresh" &&
      std::binary_search(boundaries_.begin(), boundaries_.end(), completed_steps)) {
    if (options_.defer_refresh_while_damped && damped_) {
      refresh_pending_ = true;
      ++refreshes_deferred_;
      return {{"refresh_deferred", 1.0}};
    }
    return RefreshGuide(trainer);
  }
  return {};
}

std::map<std::string, double> WsNerfController::RefreshGuide(TrainerAccess& trainer) {
  auto clock = std::chrono::steady_clock::now();
  const double change = targets_->Refresh(trainer);
  if (options_.cycles.restart_field) trainer.ResetField(targets_->refreshes());
  refresh_pending_ = false;
  return {{"refresh_cycle", static_cast<double>(targets_->refreshes())},
          {"refresh_d_change", change},
          {"refresh_seconds", Lap(&clock)}};
}

std::map<std::string, double> WsNerfController::Telemetry() const {
  std::map<std::string, double> t = {{"ctrl_confidence", confidence_},
                                     {"ctrl_damp", damped_ ? 1.0 : 0.0},
                                     {"guide_refreshes", static_cast<double>(targets_->refreshes())}};
  // Without a guide in the last batch (its weight was 0) there is no raw loss or mask to report.
  if (guide_computed_) {
    t["loss_guide_raw"] = last_guide_loss_;
    if (options_.variant != WsNerfVariant::kNoFusion) t["guide_mask_mean"] = last_mask_mean_;
  }
  return t;
}

Json WsNerfController::ResultsRecord() const {
  Json routing = Json::array();
  for (int k = 0; k < num_experts_; ++k) routing.push_back(routing_[0][k].item<double>());
  Json boundaries = boundaries_;
  return {{"executors", executors_record_},
          {"dinov2", dinov2_ ? dinov2_->record() : Json("unused (no-world-state)")},
          {"controller",
           {{"variant", WsNerfVariantName(options_.variant)},
            {"options", WsNerfOptionsToJson(options_)},
            {"reward", quality_->record()},
            {"control_steps", control_steps_},
            {"reward_rect", reward_rect_},
            {"refresh_steps", boundaries},
            {"refreshes_done", targets_->refreshes()},
            {"refreshes_deferred", refreshes_deferred_},
            {"final_confidence", confidence_},
            {"final_routing", routing},
            {"final_damped", damped_},
            {"network_parameters", [&] {
               int64_t n = 0;
               for (const auto& p : network_->parameters()) n += p.numel();
               return n;
             }()}}}};
}

std::map<std::string, at::Tensor> WsNerfController::State() const {
  std::map<std::string, at::Tensor> state;
  AppendModuleState(*network_, "net.", &state);
  state["adam"] = OptimizerToTensor(*optimizer_);
  for (const auto& [k, v] : network_->memory->State()) state["memory." + k] = v;
  for (const auto& [k, v] : damping_.State()) state["damping." + k] = v;
  if (targets_->initialized()) targets_->AppendState("guide.", &state);
  state["held"] = at::tensor({static_cast<double>(control_steps_), has_previous_ ? 1.0 : 0.0,
                              previous_quality_, previous_confidence_, confidence_, offset_,
                              damped_ ? 1.0 : 0.0, refresh_pending_ ? 1.0 : 0.0,
                              static_cast<double>(refreshes_deferred_)},
                             at::kDouble);
  state["routing"] = routing_;
  state["previous_routing"] = previous_routing_;
  return state;
}

void WsNerfController::LoadState(const std::map<std::string, at::Tensor>& state) {
  LoadModuleState(*network_, "net.", state);
  LoadOptimizerFromTensor(optimizer_.get(), RequireState(state, "adam"), "ws-nerf controller");
  auto sub = [&](const std::string& prefix) {
    std::map<std::string, at::Tensor> out;
    for (const auto& [k, v] : state) {
      if (k.rfind(prefix, 0) == 0) out[k.substr(prefix.size())] = v;
    }
    return out;
  };
  network_->memory->LoadState(sub("memory."));
  damping_.LoadState(sub("damping."));
  int slots = 0;
  while (state.count("guide.d." + std::to_string(slots))) ++slots;
  WSNERF_USER_CHECK(slots > 0, "checkpoint lacks the ws-nerf guide images (guide.d.0)");
  targets_->LoadState("guide.", state, slots);
  // 7 entries: a checkpoint written before refreshes could be deferred (none was pending).
  const at::Tensor& stored = RequireState(state, "held");
  WSNERF_USER_CHECK(stored.dim() == 1 && (stored.size(0) == 7 || stored.size(0) == 9),
                    "checkpoint hook state 'held' has shape ", stored.sizes(), ", expected [9]");
  const at::Tensor held =
      at::cat({stored.to(at::kDouble), at::zeros({9 - stored.size(0)}, at::kDouble)});
  control_steps_ = static_cast<int64_t>(held[0].item<double>());
  has_previous_ = held[1].item<double>() != 0;
  previous_quality_ = held[2].item<double>();
  previous_confidence_ = held[3].item<double>();
  confidence_ = held[4].item<double>();
  offset_ = held[5].item<double>();
  damped_ = held[6].item<double>() != 0;
  refresh_pending_ = held[7].item<double>() != 0;
  refreshes_deferred_ = static_cast<int64_t>(held[8].item<double>());
  routing_ = RequireState(state, "routing", {1, num_experts_}).clone();
  previous_routing_ = RequireState(state, "previous_routing", {1, num_experts_}).clone();
}

}  // namespace wsnerf
