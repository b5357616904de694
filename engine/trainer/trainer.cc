#include "engine/trainer/trainer.h"

#include <torch/optim/adam.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/logging.h"
#include "core/progress.h"
#include "core/psnr.h"
#include "core/seed.h"
#include "engine/field/field.h"
#include "engine/field/occupancy_grid.h"
#include "engine/field/renderer.h"
#include "engine/trainer/checkpoint.h"
#include "engine/trainer/telemetry.h"

namespace wsnerf {
namespace {

constexpr int kGroupGrid = 0, kGroupMlp = 1;

at::Tensor ReadSrgb(const std::string& path) {
  Image image = ToSrgb(ReadImage(path));
  return image.data.contiguous();
}

// Not metrics' Psnr: that one refuses non-finite pixels, and a diverging probe must read NaN.
double PsnrOf(const at::Tensor& a, const at::Tensor& b) {
  return PsnrFromMse((a.to(at::kDouble) - b.to(at::kDouble)).pow(2).mean().item<double>());
}

std::string Fixed(double v, int digits) { return fmt::format("{:.{}f}", v, digits); }

}  // namespace

std::string CheckpointPath(const std::string& run_dir) {
  return (std::filesystem::path(run_dir) / "checkpoints" / "latest.pt").string();
}
std::string TelemetryPath(const std::string& run_dir) {
  return (std::filesystem::path(run_dir) / "telemetry.jsonl").string();
}

void SceneBoxFromCameras(const Scene& scene, double near, double far,
                         std::array<double, 3>* center, std::array<double, 3>* half_extent) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const View& view : scene.views) {
    const Camera& c = view.camera;
    const double us[2] = {0.0, static_cast<double>(c.width)};
    const double vs[2] = {0.0, static_cast<double>(c.height)};
    for (double depth : {near, far}) {
      for (double u : us) {
        for (double v : vs) {
          Eigen::Vector3d p((u - c.cx) / c.fx * depth, (v - c.cy) / c.fy * depth, depth);
          Eigen::Vector3d w = c.Rotation() * p + c.Center();
          lo = lo.cwiseMin(w);
          hi = hi.cwiseMax(w);
        }
      }
    }
  }
  for (int d = 0; d < 3; ++d) {
    (*center)[d] = 0.5 * (lo[d] + hi[d]);
    (*half_extent)[d] = std::max(1e-3, 0.5 * (hi[d] - lo[d]) * 1.05);
  }
}

void ResolveAutoBounds(const Scene& scene, TrainerOptions* options) {
  if (!options->auto_bounds) return;
  options->render.near = scene.near;
  options->render.far = scene.far;
  SceneBoxFromCameras(scene, scene.near, scene.far, &options->field.contraction.center,
                      &options->field.contraction.half_extent);
}

Trainer::Trainer(const Scene& scene, const TrainerOptions& options, uint64_t seed,
                 std::string run_dir, std::shared_ptr<TrainerHooks> hooks)
    : scene_(scene), options_(options), seed_(seed), run_dir_(std::move(run_dir)),
      hooks_(std::move(hooks)), prune_schedule_(options.render.prune) {
  if (!hooks_) hooks_ = std::make_shared<TrainerHooks>();
  scene_.Check();
  train_views_ = scene_.TrainIndices();
  WSNERF_USER_CHECK(!train_views_.empty(), "scene ", scene_.root, ": no training views");
  ResolveAutoBounds(scene_, &options_);
  options_.Check();
  WSNERF_USER_CHECK(options_.device == "cpu",
                    "trainer.device 'cuda' is not supported by this build's trainer yet");

  // Observations and targets.
  std::vector<Camera> cameras;
  std::vector<at::Tensor> targets;
  for (int view_index : train_views_) {
    const View& view = scene_.views[view_index];
    at::Tensor blurry = ReadSrgb(scene_.ResolvePath(view.image_path));
    WSNERF_USER_CHECK(blurry.size(0) == view.camera.height && blurry.size(1) == view.camera.width,
                      scene_.ResolvePath(view.image_path), ": image is ", blurry.size(1), "x",
                      blurry.size(0), " but its camera says ", view.camera.width, "x",
                      view.camera.height);
    blurry_.push_back(blurry);
    if (options_.training_images == TrainingImages::kSharp) {
      WSNERF_USER_CHECK(!view.sharp_path.empty(), "scene ", scene_.root, ": training view '",
                        view.name,
                        "' has no sharp ground truth (images_test/); training on sharp images "
                        "(sharp-oracle) needs it for every training view");
      at::Tensor sharp = ReadSrgb(scene_.ResolvePath(view.sharp_path));
      WSNERF_USER_CHECK(sharp.sizes() == blurry.sizes(), scene_.ResolvePath(view.sharp_path),
                        ": sharp GT size differs from the blurry view");
      targets.push_back(sharp);
    } else {
      targets.push_back(blurry);
    }
    cameras.push_back(view.camera);
  }
  target_replaced_.assign(train_views_.size(), false);
  cameras_ = TrainingCameras(std::move(cameras));

  // Probe: the first test view that has an image file.
  for (int v : scene_.TestIndices()) {
    const std::string path = scene_.ResolvePath(scene_.views[v].image_path);
    if (std::filesystem::exists(path)) {
      probe_view_ = v;
      probe_gt_ = ReadSrgb(path);
      break;
    }
  }

  SeedEverything(seed_);
  sampler_ = std::make_unique<PatchSampler>(options_.sampler, targets, seed_ ^ 0x5a4d504cULL);
  field_ = std::make_shared<RadianceField>(options_.field);
  occupancy_ = std::make_unique<OccupancyGrid>(options_.occupancy);
  if (options_.blur_model) {
    trajectories_ = std::make_unique<CameraTrajectories>(
        static_cast<int>(train_views_.size()), options_.trajectory, seed_ ^ 0x7472616aULL);
    if (options_.trajectory.anchor_middle) trajectories_->AnchorMiddle();
  }
  if (options_.blur_kernel == BlurKernel::kDeformableSparse) {
    kernel_ = std::make_shared<DeformableKernel>(static_cast<int>(train_views_.size()),
                                                 options_.kernel, seed_ ^ 0x64736b6eULL);
  }

  std::vector<torch::optim::OptimizerParamGroup> groups;
  auto adam = [&](double lr) {
    return std::make_unique<torch::optim::AdamOptions>(
        torch::optim::AdamOptions(lr)
            .betas({options_.adam_beta1, options_.adam_beta2})
            .eps(options_.adam_eps));
  };
  groups.emplace_back(field_->GridParameters(), adam(options_.lr_grid_init));
  groups.emplace_back(field_->MlpParameters(), adam(options_.lr_mlp_init));
  if (trajectories_) {
    pose_group_ = static_cast<int>(groups.size());
    groups.emplace_back(std::vector<at::Tensor>{trajectories_->parameters()},
                        adam(options_.lr_pose_init));
  }
  if (kernel_) {
    kernel_group_ = static_cast<int>(groups.size());
    groups.emplace_back(kernel_->parameters(), adam(options_.lr_kernel_init));
  }
  optimizer_ = std::make_unique<torch::optim::Adam>(
      groups, torch::optim::AdamOptions(options_.lr_mlp_init));
}

Trainer::~Trainer() = default;

int Trainer::SlotOfView(int view) const {
  for (size_t i = 0; i < train_views_.size(); ++i)
    if (train_views_[i] == view) return static_cast<int>(i);
  return -1;
}

void Trainer::ResetField(int generation) {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  at::Tensor saved;
  {
    std::lock_guard<std::mutex> lock(gen.mutex());
    saved = gen.get_state();
    gen.set_current_seed(seed_ ^ (0x72657365ULL + static_cast<uint64_t>(generation)));
  }
  std::vector<at::Tensor> old_params = field_->parameters();
  field_ = std::make_shared<RadianceField>(options_.field);
  {
    std::lock_guard<std::mutex> lock(gen.mutex());
    gen.set_state(saved);  // the training draws continue as if no reset had happened
  }
  // Drop the Adam moments of the old parameters and hand the new ones to their groups.
  auto& state = optimizer_->state();
  for (const at::Tensor& p : old_params) state.erase(c10::guts::to_string(p.unsafeGetTensorImpl()));
  optimizer_->param_groups()[kGroupGrid].params() = field_->GridParameters();
  optimizer_->param_groups()[kGroupMlp].params() = field_->MlpParameters();
  occupancy_ = std::make_unique<OccupancyGrid>(options_.occupancy);
  prune_schedule_ = PruneSchedule(options_.render.prune);
}

const at::Tensor& Trainer::TrainingTarget(int slot) const { return sampler_->Image(slot); }

void Trainer::SetTrainingTarget(int slot, const at::Tensor& srgb) {
  WSNERF_CHECK(slot >= 0 && slot < static_cast<int>(train_views_.size()), "bad slot ", slot);
  WSNERF_CHECK(srgb.sizes() == blurry_[slot].sizes(), "SetTrainingTarget: size mismatch");
  sampler_->SetImage(slot, srgb.detach().to(at::kFloat).contiguous());
  target_replaced_[slot] = true;
}

void Trainer::SetLearningRates() {
  auto set = [&](int group, double lr) {
    auto& o = static_cast<torch::optim::AdamOptions&>(optimizer_->param_groups()[group].options());
    o.lr(lr);
  };
  const int64_t total = options_.iterations;
  set(kGroupGrid, ExponentialDecay(options_.lr_grid_init, options_.lr_grid_final, step_, total));
  set(kGroupMlp, ExponentialDecay(options_.lr_mlp_init, options_.lr_mlp_final, step_, total));
  if (pose_group_ >= 0) {
    set(pose_group_, ExponentialDecay(options_.lr_pose_init, options_.lr_pose_final, step_, total));
  }
  if (kernel_group_ >= 0) {
    set(kernel_group_,
        ExponentialDecay(options_.lr_kernel_init, options_.lr_kernel_final, step_, total));
  }
}

void Trainer::Diverged(const std::string& what) {
  std::string where = last_good_checkpoint_step_ >= 0
                          ? fmt::format("the last good checkpoint ({}, step {}) is kept",
                                        CheckpointPath(run_dir_), last_good_checkpoint_step_)
                          : std::string("no checkpoint was written yet");
  throw TrainingDivergedError(fmt::format(
      "training diverged at step {}: {}; {}. Lower the learning rates (--set "
      "trainer.lr_grid_init=..., trainer.lr_mlp_init=...) and run again.",
      step_, what, where));
}

void Trainer::CheckParametersFinite(const char* when) {
  at::NoGradGuard no_grad;
  for (const auto& item : field_->named_parameters()) {
    if (!at::isfinite(item.value()).all().item<bool>()) {
      Diverged(fmt::format("parameter '{}' holds NaN/Inf ({})", item.key(), when));
    }
  }
  if (trajectories_ && !at::isfinite(trajectories_->parameters()).all().item<bool>()) {
    Diverged(fmt::format("trajectory offsets hold NaN/Inf ({})", when));
  }
  if (kernel_) {
    for (const auto& item : kernel_->named_parameters()) {
      if (!at::isfinite(item.value()).all().item<bool>()) {
        Diverged(fmt::format("kernel parameter '{}' holds NaN/Inf ({})", item.key(), when));
      }
    }
  }
}

bool Trainer::KernelActiveAt(int64_t step) const {
  if (!kernel_) return false;
  return step >= static_cast<int64_t>(std::ceil(options_.kernel.start_fraction *
                                                static_cast<double>(options_.iterations)));
}

double Trainer::Step() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  SetLearningRates();
  field_->train();
  if (options_.use_occupancy) {
    at::NoGradGuard no_grad;
    occupancy_->UpdateEveryNSteps(*field_, step_, RenderStepSize(options_.render));
  }
  PatchBatch batch = sampler_->Sample();
  PatchBatch scatter = sampler_->SampleScatter();
  const bool has_scatter = scatter.NumPatches() > 0;
  // Deblur-NeRF: K rays per pixel from the kernel (after its start); point 0 is the reference.
  const bool use_kernel = KernelActiveAt(step_);
  KernelOutput kernel;
  Rays rays;
  if (use_kernel) {
    kernel = kernel_->ForBatch(batch, cameras_, /*jitter=*/true);
    rays = KernelBatchRays(batch, cameras_, kernel);
    if (has_scatter) {
      const KernelOutput more = kernel_->ForBatch(scatter, cameras_, /*jitter=*/true);
      rays = ConcatRays(rays, KernelBatchRays(scatter, cameras_, more));
      kernel = ConcatKernelOutputs(kernel, more);
    }
  } else {
    rays = MakeBatchRays(batch, cameras_, trajectories_.get());
    if (has_scatter) rays = ConcatRays(rays, MakeBatchRays(scatter, cameras_, trajectories_.get()));
  }
  const int n = trajectories_ ? options_.trajectory.num_virtual_cameras
                              : (use_kernel ? static_cast<int>(kernel.NumPoints()) : 1);
  RenderOptions render = options_.render;
  render.rays_per_background = n;  // the n rays of a pixel (virtual cameras, kernel points)
  render.prune = prune_schedule_.OptionsAt(step_);
  RenderOutput out = Render(*field_, rays, render,
                            options_.use_occupancy ? occupancy_.get() : nullptr);
  prune_schedule_.Record(step_, out.num_marched_samples, out.num_samples);
  const int mid = trajectories_ ? options_.trajectory.MiddleIndex() : 0;
  const int64_t p = batch.NumPatches(), s = batch.patch_size, patch_pixels = batch.NumRays();
  // Per pixel of the step (patch pixels first, then the scatter pixels).
  const at::Tensor blurry_linear =
      use_kernel ? WeightedOverPoints(out.rgb, kernel.weights) : MeanOverVirtualCameras(out.rgb, n);
  const at::Tensor sharp_linear = SelectVirtualCamera(out.rgb, n, mid);
  PatchRenders renders;
  renders.num_virtual_cameras = n;
  renders.blurry_linear = blurry_linear.narrow(0, 0, patch_pixels).view({p, s, s, 3});
  renders.sharp_linear = sharp_linear.narrow(0, 0, patch_pixels).view({p, s, s, 3});
  renders.blurry = EncodeSrgbForLoss(renders.blurry_linear);
  renders.sharp = n == 1 ? renders.blurry : EncodeSrgbForLoss(renders.sharp_linear);
  renders.depth = SelectVirtualCamera(out.depth.unsqueeze(-1), n, mid)
                      .narrow(0, 0, patch_pixels).view({p, s, s});
  renders.accumulation = SelectVirtualCamera(out.accumulation.unsqueeze(-1), n, mid)
                             .narrow(0, 0, patch_pixels).view({p, s, s});

  std::map<std::string, double> terms;
  at::Tensor recon;
  if (has_scatter) {
    const int64_t q = scatter.NumPatches(), t = scatter.patch_size, rest = scatter.NumRays();
    renders.scatter = &scatter;
    renders.scatter_sharp =
        EncodeSrgbForLoss(sharp_linear.narrow(0, patch_pixels, rest)).view({q, t, t, 3});
    const at::Tensor scatter_blurry =
        n == 1 ? renders.scatter_sharp
               : EncodeSrgbForLoss(blurry_linear.narrow(0, patch_pixels, rest)).view({q, t, t, 3});
    recon = at::cat({(renders.blurry - batch.targets).pow(2).reshape({-1}),
                     (scatter_blurry - scatter.targets).pow(2).reshape({-1})})
                .mean();
  } else {
    recon = (renders.blurry - batch.targets).pow(2).mean();
  }
  terms["loss_recon"] = recon.item<double>();
  terms["psnr_batch"] = terms["loss_recon"] > 0 ? -10 * std::log10(terms["loss_recon"]) : 99.0;
  terms["accumulation"] = renders.accumulation.mean().item<double>();
  at::Tensor loss = hooks_->ReconstructionWeight(step_) * recon;
  if (trajectories_ && options_.trajectory_reg_weight > 0) {
    at::Tensor slots = at::tensor(std::vector<int64_t>(batch.slots.begin(), batch.slots.end()));
    at::Tensor control = trajectories_->parameters().index_select(0, slots);
    at::Tensor reg = options_.trajectory_reg_weight * control.pow(2).sum(-1).mean();
    terms["loss_reg"] = reg.item<double>();
    loss = loss + reg;
  }
  if (use_kernel) {
    at::NoGradGuard no_grad;
    at::Tensor w = kernel.weights.detach();
    terms["kernel_weight_ref"] = w.select(1, 0).mean().item<double>();
    terms["kernel_weight_max"] = std::get<0>(w.max(1)).mean().item<double>();
    terms["kernel_offset_px"] = kernel.pixel_offsets.detach().norm(2, -1).mean().item<double>();
  }
  if (use_kernel && options_.kernel.align_weight > 0 && !options_.kernel.anchor_first_point &&
      step_ < static_cast<int64_t>(options_.kernel.align_end_fraction *
                                   static_cast<double>(options_.iterations))) {
    at::Tensor align = options_.kernel.align_weight * kernel.align;
    terms["loss_align"] = align.item<double>();
    loss = loss + align;
  }
  const auto hook_start = Clock::now();
  for (const LossTerm& term : hooks_->ExtraLoss(batch, renders, step_, *this)) {
    terms[term.name] = term.value.item<double>();
    loss = loss + term.value;
  }
  hook_seconds_ += std::chrono::duration<double>(Clock::now() - hook_start).count();
  const double loss_value = loss.item<double>();
  if (!std::isfinite(loss_value)) Diverged(fmt::format("the loss is {}", loss_value));
  optimizer_->zero_grad();
  loss.backward();
  optimizer_->step();
  if (trajectories_ && options_.trajectory.anchor_middle) trajectories_->AnchorMiddle();
  ++step_;
  if (step_ % options_.param_check_every == 0) CheckParametersFinite("after the optimizer step");

  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  train_seconds_ += seconds;
  rays_rendered_ += rays.Size();
  last_step_rays_per_s_ = rays.Size() / std::max(seconds, 1e-9);
  last_samples_per_ray_ = static_cast<double>(out.num_samples) / std::max<int64_t>(1, rays.Size());
  last_marched_per_ray_ =
      static_cast<double>(out.num_marched_samples) / std::max<int64_t>(1, rays.Size());
  terms["loss"] = loss_value;
  for (const auto& [k, v] : terms) window_sum_[k] += v;
  ++window_count_;
  return loss_value;
}

void Trainer::WriteTelemetry(double loss, const std::map<std::string, double>& extra, bool force) {
  if (window_count_ == 0 && !force) return;
  Json record = {{"step", step_}};
  for (const auto& [k, v] : window_sum_) record[k] = v / std::max<int64_t>(1, window_count_);
  if (window_count_ == 0) record["loss"] = loss;
  for (const auto& [k, v] : extra) record[k] = v;
  auto lr = [&](int group) {
    return static_cast<torch::optim::AdamOptions&>(optimizer_->param_groups()[group].options()).lr();
  };
  record["lr_grid"] = lr(kGroupGrid);
  record["lr_mlp"] = lr(kGroupMlp);
  if (kernel_group_ >= 0) record["lr_kernel"] = lr(kernel_group_);
  if (trajectories_) {
    record["lr_pose"] = lr(pose_group_);
    at::NoGradGuard no_grad;
    record["trajectory_offset_rms"] =
        trajectories_->parameters().pow(2).mean().sqrt().item<double>();
  }
  record["rays_per_s"] = last_step_rays_per_s_;
  record["samples_per_ray"] = last_samples_per_ray_;
  record["marched_samples_per_ray"] = last_marched_per_ray_;
  record["occupied_fraction"] = occupancy_->OccupiedFraction();
  record["train_seconds"] = train_seconds_;
  for (const auto& [k, v] : hooks_->Telemetry()) record[k] = v;
  for (auto it = record.begin(); it != record.end(); ++it) last_telemetry_[it.key()] = it.value();
  if (telemetry_) telemetry_->Write(record);
  window_sum_.clear();
  window_count_ = 0;
}

void Trainer::WriteEvent(const std::string& name, const std::map<std::string, double>& scalars) {
  if (scalars.empty()) return;
  Json record = {{"step", step_}, {"event", name}};
  for (const auto& [k, v] : scalars) {
    record[k] = v;
    last_telemetry_[k] = v;
  }
  if (telemetry_) telemetry_->Write(record);
}

void Trainer::SaveCheckpointTo(const std::string& path) {
  CheckParametersFinite("before writing a checkpoint");
  CheckpointData data;
  data.step = step_;
  for (const auto& item : field_->named_parameters()) data.tensors["field." + item.key()] = item.value();
  for (const auto& item : field_->named_buffers()) data.tensors["buffer." + item.key()] = item.value();
  data.tensors["occupancy.values"] = occupancy_->values();
  if (trajectories_) data.tensors["trajectories"] = trajectories_->parameters();
  if (kernel_) {
    for (const auto& item : kernel_->named_parameters()) data.tensors["kernel." + item.key()] = item.value();
  }
  data.tensors["rng.sampler"] = StringToTensor(sampler_->SaveState());
  {
    at::Generator gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    data.tensors["rng.torch"] = gen.get_state();
  }
  for (size_t i = 0; i < target_replaced_.size(); ++i) {
    if (target_replaced_[i]) data.tensors["target." + std::to_string(i)] = sampler_->Image(i);
  }
  for (const auto& [k, v] : hooks_->State()) data.tensors["hooks." + k] = v;
  data.meta = {{"train_seconds", train_seconds_},
               {"hook_seconds", hook_seconds_},
               {"rays_rendered", rays_rendered_},
               {"last_probe_psnr", last_probe_psnr_},
               {"prune_active", prune_schedule_.active()},
               {"iterations", options_.iterations}};
  SaveCheckpoint(path, data, optimizer_.get());
  last_good_checkpoint_step_ = step_;
}

void Trainer::Restore(const std::string& path) {
  CheckpointData data = LoadCheckpoint(path, optimizer_.get());
  at::NoGradGuard no_grad;
  auto take = [&](const std::string& name) -> at::Tensor& {
    auto it = data.tensors.find(name);
    WSNERF_FILE_CHECK(it != data.tensors.end(), path, "checkpoint lacks '", name,
                      "' (made with a different configuration?)");
    return it->second;
  };
  for (auto& item : field_->named_parameters()) {
    at::Tensor& t = take("field." + item.key());
    WSNERF_FILE_CHECK(t.sizes() == item.value().sizes(), path, "shape of 'field.", item.key(),
                      "' differs from the configuration");
    item.value().copy_(t);
  }
  for (auto& item : field_->named_buffers()) item.value().copy_(take("buffer." + item.key()));
  occupancy_->SetValues(take("occupancy.values"));
  if (trajectories_) {
    at::Tensor& t = take("trajectories");
    WSNERF_FILE_CHECK(t.sizes() == trajectories_->parameters().sizes(), path,
                      "trajectory shape differs from the configuration");
    trajectories_->parameters().copy_(t);
  }
  if (kernel_) {
    for (auto& item : kernel_->named_parameters()) {
      at::Tensor& t = take("kernel." + item.key());
      WSNERF_FILE_CHECK(t.sizes() == item.value().sizes(), path, "shape of 'kernel.", item.key(),
                        "' differs from the configuration");
      item.value().copy_(t);
    }
  }
  sampler_->LoadState(TensorToString(take("rng.sampler")));
  {
    at::Generator gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    gen.set_state(take("rng.torch"));
  }
  for (size_t i = 0; i < target_replaced_.size(); ++i) {
    auto it = data.tensors.find("target." + std::to_string(i));
    if (it != data.tensors.end()) SetTrainingTarget(static_cast<int>(i), it->second);
  }
  std::map<std::string, at::Tensor> hook_state;
  for (const auto& [k, v] : data.tensors) {
    if (k.rfind("hooks.", 0) == 0) hook_state[k.substr(6)] = v;
  }
  hooks_->LoadState(hook_state);
  step_ = data.step;
  train_seconds_ = data.meta.value("train_seconds", 0.0);
  hook_seconds_ = data.meta.value("hook_seconds", 0.0);
  rays_rendered_ = data.meta.value("rays_rendered", int64_t{0});
  last_probe_psnr_ = data.meta.value("last_probe_psnr", 0.0);
  prune_schedule_.set_active(data.meta.value("prune_active", true));
  last_good_checkpoint_step_ = step_;
}

RenderOptions Trainer::EvalRenderOptions() const {
  RenderOptions o = options_.render;
  o.stratified = false;
  o.random_background = false;
  if (options_.eval_samples_per_ray > 0) o.max_samples_per_ray = options_.eval_samples_per_ray;
  return o;
}

Image Trainer::RenderPixels(const Rays& rays, int w, int h) {
  field_->eval();
  RenderOutput out = RenderNoGrad(*field_, rays, EvalRenderOptions(),
                                  options_.use_occupancy ? occupancy_.get() : nullptr);
  field_->train();
  Image image;
  image.color_space = ColorSpace::kLinear;
  image.data = out.rgb.detach().to(at::kCPU).view({h, w, 3}).clamp(0, 1).contiguous();
  return image;
}

Image Trainer::RenderTrainCrop(int slot, int x0, int y0, int w, int h) {
  const Camera& camera = cameras_.camera(slot);
  if (w <= 0 || h <= 0) { x0 = 0; y0 = 0; w = camera.width; h = camera.height; }
  WSNERF_CHECK(x0 >= 0 && y0 >= 0 && x0 + w <= camera.width && y0 + h <= camera.height,
               "crop outside the image");
  const int k = trajectories_ ? options_.trajectory.MiddleIndex() : -1;
  return RenderPixels(MakeSlotRays(cameras_, trajectories_.get(), slot, k, PatchPixels(x0, y0, w, h)),
                      w, h);
}

Image Trainer::RenderViewCrop(int view, int x0, int y0, int w, int h) {
  WSNERF_CHECK(view >= 0 && view < static_cast<int>(scene_.views.size()), "bad view ", view);
  const Camera& camera = scene_.views[view].camera;
  if (w <= 0 || h <= 0) { x0 = 0; y0 = 0; w = camera.width; h = camera.height; }
  return RenderPixels(CameraRays(camera, camera.world_from_camera, PatchPixels(x0, y0, w, h)), w, h);
}

Image Trainer::RenderViewSrgb(int view) {
  const int slot = SlotOfView(view);
  Image linear = slot >= 0 ? RenderTrainCrop(slot) : RenderViewCrop(view);
  return ToSrgb(linear);
}

double Trainer::ProbePsnr() {
  if (probe_view_ >= 0) return PsnrOf(RenderViewSrgb(probe_view_).data, probe_gt_);
  return PsnrOf(ToSrgb(RenderTrainCrop(0)).data, sampler_->Image(0));
}

TrainSummary Trainer::Train() {
  TrainSummary summary;
  const bool persist = !run_dir_.empty();
  if (persist && std::filesystem::exists(CheckpointPath(run_dir_))) {
    Restore(CheckpointPath(run_dir_));
    summary.resumed_from = step_;
    LogInfo("resuming from {} at step {}", CheckpointPath(run_dir_), step_);
  }
  if (persist) {
    CreateDirectories(run_dir_);
    telemetry_ = std::make_unique<TelemetryWriter>(TelemetryPath(run_dir_),
                                                   summary.resumed_from >= 0 ? step_ : -1);
  }
  using Clock = std::chrono::steady_clock;
  auto timed_hook = [&](const auto& call) {
    const auto start = Clock::now();
    call();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    hook_seconds_ += seconds;
    train_seconds_ += seconds;
  };
  timed_hook([&] { hooks_->OnStart(*this); });
  const std::vector<TrainerHooks::Schedule> schedules = hooks_->Schedules();
  const bool probing = options_.probe_every > 0;
  summary.first_probe_psnr = std::numeric_limits<double>::quiet_NaN();
  if (probing && step_ == 0) {
    summary.first_probe_psnr = ProbePsnr();
    last_probe_psnr_ = summary.first_probe_psnr;
    WriteTelemetry(0.0, {{"probe_psnr", summary.first_probe_psnr}}, /*force=*/true);
  }
  Progress progress("train", options_.iterations);
  progress.min_interval_s = options_.progress_interval_s;
  bool first_window = summary.resumed_from < 0;
  double window_loss = 0;
  int64_t window_n = 0;
  while (step_ < options_.iterations) {
    const double loss = Step();
    window_loss += loss;
    ++window_n;
    std::map<std::string, double> extra;
    bool force = false;
    for (const TrainerHooks::Schedule& schedule : schedules) {
      if (schedule.every <= 0 || step_ % schedule.every != 0) continue;
      std::map<std::string, double> scalars;
      timed_hook([&] { scalars = hooks_->OnSchedule(schedule.name, step_, *this); });
      WriteEvent(schedule.name, scalars);
    }
    if (probing && (step_ % options_.probe_every == 0 || step_ == options_.iterations)) {
      last_probe_psnr_ = ProbePsnr();
      extra["probe_psnr"] = last_probe_psnr_;
      force = true;
    }
    if (step_ % options_.log_every == 0 || force || step_ == options_.iterations) {
      const double mean_loss = window_loss / std::max<int64_t>(1, window_n);
      if (first_window) {
        summary.first_loss = mean_loss;
        first_window = false;
      }
      summary.last_loss = mean_loss;
      window_loss = 0;
      window_n = 0;
      WriteTelemetry(loss, extra, force);
    }
    progress.Update(step_, fmt::format("loss {} probe {} dB  {} rays/s", Fixed(loss, 5),
                                       probing ? Fixed(last_probe_psnr_, 2) : std::string("-"),
                                       Fixed(last_step_rays_per_s_, 0)));
    if (persist && options_.checkpoint_every > 0 && step_ % options_.checkpoint_every == 0 &&
        step_ < options_.iterations) {
      SaveCheckpointTo(CheckpointPath(run_dir_));
    }
  }
  timed_hook([&] { hooks_->OnFinish(*this); });
  if (persist) SaveCheckpointTo(CheckpointPath(run_dir_));
  progress.Finish(fmt::format("loss {} probe {} dB", Fixed(summary.last_loss, 5),
                              Fixed(last_probe_psnr_, 2)));
  summary.steps = step_;
  summary.train_seconds = train_seconds_;
  summary.hook_seconds = hook_seconds_;
  summary.rays_rendered = rays_rendered_;
  summary.rays_per_second = rays_rendered_ / std::max(train_seconds_, 1e-9);
  summary.rays_per_second_without_hooks =
      rays_rendered_ / std::max(train_seconds_ - hook_seconds_, 1e-9);
  summary.last_probe_psnr = probing ? last_probe_psnr_ : std::numeric_limits<double>::quiet_NaN();
  telemetry_.reset();
  return summary;
}

}  // namespace wsnerf
