#include "ws_nerf/deblur_training.h"

#include <ATen/CPUGeneratorImpl.h>
#include <sys/resource.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adamw.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <random>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/image.h"
#include "core/image_io.h"
#include "core/logging.h"
#include "core/progress.h"
#include "core/safetensors.h"
#include "core/sha256.h"
#include "datasets/scene_io.h"
#include "metrics/psnr.h"
#include "ws_nerf/checkpoint.h"
#include "ws_nerf/reward_model.h"
#include "ws_nerf/telemetry.h"
#include "ws_nerf/train_options.h"
#include "ws_nerf/trainer.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

constexpr const char* kCommandName = "train-deblur";
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// SplitMix64: decorrelates the (seed, stage, step, sample) tuples the random streams start from.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
uint64_t StreamSeed(uint64_t seed, uint64_t stage, uint64_t step, uint64_t item = 0) {
  return Mix(Mix(Mix(seed) ^ (stage * 0x632BE59BD9B4E019ull)) ^ step) ^ Mix(item + 17);
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);  // always drawn
  return lo + (hi - lo) * u;
}

void CheckNonNegative(double v, const char* name) {
  WSNERF_USER_CHECK(std::isfinite(v) && v >= 0, name, " must be finite and >= 0, got ", v);
}

std::string ConfigPath(const std::string& dir) { return (fs::path(dir) / "config.json").string(); }
std::string ResultsPath(const std::string& dir) {
  return (fs::path(dir) / "results.json").string();
}
std::string WeightsPath(const std::string& dir, const std::string& stage) {
  return (fs::path(dir) / (stage + ".safetensors")).string();
}
std::string StageCheckpointPath(const std::string& dir, const std::string& stage) {
  return (fs::path(dir) / "checkpoints" / (stage + ".pt")).string();
}

int64_t PeakMemory() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<int64_t>(usage.ru_maxrss) * 1024;
}

// ---- Data ----------------------------------------------------------------------------------

struct DeblurView {
  std::string split, scene, name;  // scene: relative folder, e.g. "motion/train/scene000"
  at::Tensor blurry, sharp;        // [3,H,W] sRGB
  at::Tensor render;               // [3,H,W] bootstrap render (undefined otherwise)
  bool validation = false;
};

at::Tensor ReadChw(const std::string& path) {
  return ToSrgb(ReadImage(path)).data.permute({2, 0, 1}).contiguous();
}

struct DeblurData {
  std::vector<DeblurView> views;
  std::vector<int> train, validation;  // indices into views
  std::vector<Scene> scenes;           // as read (bootstrap trains on them)
  std::vector<std::string> scene_names;
  std::vector<std::vector<int>> scene_views;  // per scene: view index per training slot
};

DeblurData LoadDeblurData(const std::string& data_dir, const std::vector<std::string>& scenes,
                          int validation_every, bool need_poses) {
  DeblurData data;
  for (const std::string& relative : scenes) {
    SceneReadOptions read;
    read.require_poses = need_poses;
    const Scene scene = ReadScene((fs::path(data_dir) / relative).string(), read);
    const std::vector<int> train = scene.TrainIndices();
    std::vector<int> slots;
    for (size_t k = 0; k < train.size(); ++k) {
      const View& v = scene.views[train[k]];
      WSNERF_USER_CHECK(!v.sharp_path.empty(), scene.root, ": training view '", v.name,
                        "' has no sharp GT in images_test/ (train-deblur needs every pair)");
      DeblurView view;
      view.split = fs::path(relative).begin()->string();
      view.scene = relative;
      view.name = v.name;
      view.blurry = ReadChw(scene.ResolvePath(v.image_path));
      view.sharp = ReadChw(scene.ResolvePath(v.sharp_path));
      WSNERF_USER_CHECK(view.blurry.sizes() == view.sharp.sizes(), scene.ResolvePath(v.sharp_path),
                        ": size differs from the blurry view");
      view.validation = (static_cast<int>(k) % validation_every) == validation_every - 1;
      (view.validation ? data.validation : data.train)
          .push_back(static_cast<int>(data.views.size()));
      slots.push_back(static_cast<int>(data.views.size()));
      data.views.push_back(std::move(view));
    }
    data.scenes.push_back(scene);
    data.scene_names.push_back(relative);
    data.scene_views.push_back(slots);
  }
  WSNERF_USER_CHECK(!data.train.empty() && !data.validation.empty(), data_dir,
                    ": too few training views for a split into training and validation views");
  return data;
}

// ---- Batches -------------------------------------------------------------------------------

struct Batch {
  at::Tensor input;  // [B,3|6,S,S]
  at::Tensor sharp;  // [B,3,S,S]
};

// Random crop + flips + transposition, identical for every tensor of a sample.
at::Tensor Augment(at::Tensor t, int flips) {
  if (flips & 1) t = t.flip({2});
  if (flips & 2) t = t.flip({1});
  if (flips & 4) t = t.transpose(1, 2);  // with the flips: the 8 rotations/reflections
  return t;
}

Batch MakeBatch(const DeblurData& data, const DeblurTrainingOptions& o, bool guided, uint64_t seed,
                int stage, int64_t step) {
  std::mt19937_64 rng(StreamSeed(seed, stage, static_cast<uint64_t>(step)));
  std::vector<at::Tensor> inputs, sharps;
  const int s = o.crop_size;
  for (int b = 0; b < o.batch_size; ++b) {
    const DeblurView& v = data.views[data.train[std::uniform_int_distribution<size_t>(
        0, data.train.size() - 1)(rng)]];
    const int64_t h = v.blurry.size(1), w = v.blurry.size(2);
    const int64_t y0 = std::uniform_int_distribution<int64_t>(0, h - s)(rng);
    const int64_t x0 = std::uniform_int_distribution<int64_t>(0, w - s)(rng);
    const int flips = o.augment ? static_cast<int>(rng() & 7) : 0;
    const uint64_t proxy_seed = rng();
    auto crop = [&](const at::Tensor& t) {
      return Augment(t.slice(1, y0, y0 + s).slice(2, x0, x0 + s), flips);
    };
    at::Tensor input = crop(v.blurry);
    if (guided) {
      at::Tensor render;
      if (v.render.defined()) {
        render = crop(v.render);
      } else {
        // Drawn on the crop plus a margin that covers the blur and warp reach (image borders
        // behave as in a full-image proxy), then cut to the crop.
        const int64_t m = static_cast<int64_t>(std::ceil(3 * o.proxy.blur_sigma_max) +
                                               std::ceil(o.proxy.shift_max + o.proxy.warp_max)) +
                          1;
        const int64_t ry0 = std::max<int64_t>(0, y0 - m), rx0 = std::max<int64_t>(0, x0 - m);
        const int64_t ry1 = std::min<int64_t>(h, y0 + s + m),
                      rx1 = std::min<int64_t>(w, x0 + s + m);
        const at::Tensor region = v.sharp.slice(1, ry0, ry1).slice(2, rx0, rx1).unsqueeze(0);
        const at::Tensor proxy = ProxyRender(region, o.proxy, proxy_seed)[0];
        render =
            Augment(proxy.slice(1, y0 - ry0, y0 - ry0 + s).slice(2, x0 - rx0, x0 - rx0 + s), flips);
      }
      input = at::cat({input, render}, 0);
    }
    inputs.push_back(input);
    sharps.push_back(crop(v.sharp));
  }
  return {at::stack(inputs).contiguous(), at::stack(sharps).contiguous()};
}

// ---- Training stages -----------------------------------------------------------------------

struct StageSummary {
  int64_t steps = 0;
  int64_t resumed_from = -1;
  double seconds = 0;
  double first_loss = NAN, last_loss = NAN;  // means over the first / last log window
  bool finished = false;
};

double CosineLr(const DeblurTrainingOptions& o, int64_t step, int64_t total) {
  const double t = static_cast<double>(step) / static_cast<double>(std::max<int64_t>(total, 1));
  return o.lr_floor + 0.5 * (o.lr - o.lr_floor) * (1.0 + std::cos(M_PI * t));
}

class StageTrainer {
 public:
  StageTrainer(const std::string& stage, int stage_id, NafNetImpl& net, int64_t steps,
               int64_t telemetry_offset, const DeblurData& data, const DeblurTrainingOptions& o,
               uint64_t seed, const std::string& dir, int64_t* session_budget)
      : stage_(stage),
        stage_id_(stage_id),
        net_(net),
        steps_(steps),
        telemetry_offset_(telemetry_offset),
        data_(data),
        o_(o),
        seed_(seed),
        dir_(dir),
        session_budget_(session_budget) {}

  StageSummary Run() {
    const at::Device device(o_.device);
    torch::optim::AdamW optimizer(net_.parameters(), torch::optim::AdamWOptions(o_.lr)
                                                         .betas({o_.beta1, o_.beta2})
                                                         .weight_decay(o_.weight_decay)
                                                         .eps(1e-8));
    StageSummary summary;
    const std::string checkpoint = StageCheckpointPath(dir_, stage_);
    int64_t step = 0;
    if (fs::exists(checkpoint)) {
      CheckpointData state = LoadCheckpoint(checkpoint, &optimizer);
      LoadModuleState(net_, "", state.tensors);
      step = state.step;
      summary.resumed_from = step;
      summary.seconds = state.meta.value("seconds", 0.0);
      if (state.meta.contains("first_loss")) summary.first_loss = state.meta["first_loss"];
      if (state.meta.contains("last_loss")) summary.last_loss = state.meta["last_loss"];
      window_sum_ = state.meta.value("window_sum", 0.0);
      window_count_ = state.meta.value("window_count", int64_t{0});
      LogInfo("{}: resuming {} from step {} of {}", dir_, stage_, step, steps_);
    }
    // A finished stage leaves the file alone (later stages' lines are theirs to keep or drop).
    std::unique_ptr<TelemetryWriter> telemetry;
    if (step < steps_) {
      telemetry = std::make_unique<TelemetryWriter>(
          (fs::path(dir_) / "telemetry.jsonl").string(),
          step > 0 || telemetry_offset_ > 0 ? telemetry_offset_ + step : -1);
    }
    net_.train();
    Progress progress("train-deblur " + stage_, steps_);
    progress.min_interval_s = o_.progress_interval_s;
    const bool guided = net_.options().in_channels == 6;
    const auto start = Clock::now();
    const double seconds_before = summary.seconds;
    while (step < steps_) {
      if (*session_budget_ == 0) {
        summary.steps = step;
        return summary;  // simulated kill: nothing more is written
      }
      const double lr = CosineLr(o_, step, steps_);
      for (auto& group : optimizer.param_groups()) {
        static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
      }
      Batch batch = MakeBatch(data_, o_, guided, seed_, stage_id_, step);
      const at::Tensor pred = net_.forward(batch.input.to(device));
      const at::Tensor loss = PsnrLoss(pred, batch.sharp.to(device));
      optimizer.zero_grad();
      loss.backward();
      const double loss_value = loss.item<double>();
      WSNERF_USER_CHECK(std::isfinite(loss_value), dir_, ": ", stage_, " training diverged (loss ",
                        loss_value, ") at step ", step, "; lower lr (--set lr=...) and run again");
      if (o_.grad_clip_norm > 0)
        torch::nn::utils::clip_grad_norm_(net_.parameters(), o_.grad_clip_norm);
      optimizer.step();
      ++step;
      if (*session_budget_ > 0) --*session_budget_;
      window_sum_ += loss_value;
      ++window_count_;
      if (step % o_.log_every == 0 || step == steps_) {
        const double mean = window_sum_ / static_cast<double>(window_count_);
        if (!std::isfinite(summary.first_loss)) summary.first_loss = mean;
        summary.last_loss = mean;
        telemetry->Write(Json{{"step", telemetry_offset_ + step},
                              {"stage", stage_},
                              {"stage_step", step},
                              {"loss", mean},
                              {"train_psnr", -mean},
                              {"lr", lr},
                              {"seconds", seconds_before + Seconds(start)}});
        progress.Update(
            step, fmt::format("loss {:.3f} (train PSNR {:.2f} dB) lr {:.2e}", mean, -mean, lr));
        window_sum_ = 0;
        window_count_ = 0;
      }
      if ((o_.checkpoint_every > 0 && step % o_.checkpoint_every == 0) || step == steps_) {
        Save(checkpoint, optimizer, step, seconds_before + Seconds(start), summary);
      }
    }
    summary.steps = step;
    summary.seconds = seconds_before + Seconds(start);
    summary.finished = true;
    // A stage that was already complete (resumed at its end) prints nothing.
    if (telemetry) progress.Finish(fmt::format("loss {:.3f}", summary.last_loss));
    return summary;
  }

 private:
  void Save(const std::string& path, const torch::optim::Optimizer& optimizer, int64_t step,
            double seconds, const StageSummary& summary) {
    CheckpointData state;
    state.step = step;
    AppendModuleState(net_, "", &state.tensors);
    state.meta = Json{{"stage", stage_}, {"seconds", seconds}};
    if (std::isfinite(summary.first_loss)) state.meta["first_loss"] = summary.first_loss;
    if (std::isfinite(summary.last_loss)) state.meta["last_loss"] = summary.last_loss;
    // The open telemetry window, so that a resumed run logs the same means.
    state.meta["window_sum"] = window_sum_;
    state.meta["window_count"] = window_count_;
    CreateDirectories(fs::path(path).parent_path().string());
    SaveCheckpoint(path, state, &optimizer);
  }

  std::string stage_;
  int stage_id_;
  NafNetImpl& net_;
  int64_t steps_, telemetry_offset_;
  const DeblurData& data_;
  const DeblurTrainingOptions& o_;
  uint64_t seed_;
  std::string dir_;
  int64_t* session_budget_;
  double window_sum_ = 0;  // losses since the last telemetry line
  int64_t window_count_ = 0;
};

Json StageJson(const StageSummary& s) {
  auto number = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"steps", s.steps},
              {"resumed_from", s.resumed_from},
              {"seconds", s.seconds},
              {"first_loss", number(s.first_loss)},
              {"last_loss", number(s.last_loss)}};
}

// ---- Bootstrap renders ---------------------------------------------------------------------

// Replaces every training target by N0's output (DeepDeblurRF: the RF is fitted to the
// deblurred images).
class N0TargetHooks : public TrainerHooks {
 public:
  explicit N0TargetHooks(std::vector<at::Tensor> targets) : targets_(std::move(targets)) {}
  void OnStart(TrainerAccess& trainer) override {
    for (size_t slot = 0; slot < targets_.size(); ++slot) {
      trainer.SetTrainingTarget(static_cast<int>(slot), targets_[slot]);
    }
  }

 private:
  std::vector<at::Tensor> targets_;
};

TrainerOptions BootstrapTrainerOptions(const Json& json) {
  TrainerOptions options;
  ReadTrainerOptions(json, "train-deblur: bootstrap_trainer", &options);
  options.Check();
  return options;
}

// Fits one radiance field per training scene to N0's outputs and stores the renders of its
// training views in DeblurView::render; each scene's renders are cached under OUT/bootstrap/.
Json BootstrapRenders(DeblurData* data, NafNetImpl& n0, const DeblurTrainingOptions& o,
                      uint64_t seed, const std::string& dir, double* seconds) {
  const TrainerOptions trainer_options = BootstrapTrainerOptions(o.bootstrap_trainer);
  const auto start = Clock::now();
  Json record = Json::object();
  for (size_t s = 0; s < data->scenes.size(); ++s) {
    const std::string cache =
        (fs::path(dir) / "bootstrap" /
         (data->scene_names[s].substr(0, data->scene_names[s].find('/')) + "_" +
          fs::path(data->scene_names[s]).filename().string() + ".safetensors"))
            .string();
    std::vector<int>& slots = data->scene_views[s];
    if (!fs::exists(cache)) {
      std::vector<at::Tensor> targets;
      for (int v : slots) {
        targets.push_back(RunNafNet(n0, data->views[v].blurry.permute({1, 2, 0})));
      }
      LogInfo("bootstrap: fitting a radiance field to N0's outputs on {} ({} iterations)",
              data->scene_names[s], trainer_options.iterations);
      Trainer trainer(data->scenes[s], trainer_options, seed + s, "",
                      std::make_shared<N0TargetHooks>(targets));
      trainer.Train();
      std::map<std::string, at::Tensor> renders;
      for (size_t slot = 0; slot < slots.size(); ++slot) {
        // The trainer renders linear radiance; Ng sees sRGB like its blurry input.
        renders[data->views[slots[slot]].name] =
            ToSrgb(trainer.RenderTrainCrop(static_cast<int>(slot))).data.contiguous();
      }
      CreateDirectories(fs::path(cache).parent_path().string());
      WriteSafetensors(cache, renders);
    }
    const SafetensorsFile file = ReadSafetensors(cache);
    double psnr_sum = 0;
    for (int v : slots) {
      DeblurView& view = data->views[v];
      const at::Tensor& r = file.Get(view.name, {view.blurry.size(1), view.blurry.size(2), 3});
      view.render = r.permute({2, 0, 1}).contiguous();
      psnr_sum += Psnr(r, view.sharp.permute({1, 2, 0}));
    }
    record[data->scene_names[s]] = {
        {"render_psnr_vs_gt", psnr_sum / slots.size()}, {"file", cache}, {"sha256", file.sha256}};
  }
  *seconds = Seconds(start);
  return record;
}

// ---- Validation ----------------------------------------------------------------------------

Json Validate(const DeblurData& data, NafNetImpl& n0, NafNetImpl& ng,
              const DeblurTrainingOptions& o, uint64_t seed, double* seconds) {
  const auto start = Clock::now();
  const bool bootstrap = o.render_input == RenderInput::kBootstrap;
  std::vector<std::string> columns = {"blurry", "n0", "ng_proxy", "ng_blurry"};
  if (bootstrap) columns.push_back("ng_bootstrap");
  std::map<std::string, std::map<std::string, double>> sums;  // split ("all") -> column -> sum
  std::map<std::string, int> counts;
  Json per_view = Json::array();
  for (int index : data.validation) {
    const DeblurView& v = data.views[index];
    const at::Tensor blurry = v.blurry.permute({1, 2, 0}).contiguous();
    const at::Tensor gt = v.sharp.permute({1, 2, 0}).contiguous();
    // A fixed proxy per view (drawn from the training distribution) keeps results comparable.
    const at::Tensor proxy =
        ProxyRender(v.sharp.unsqueeze(0), o.proxy, StreamSeed(seed, 99, index))[0].permute(
            {1, 2, 0});
    std::map<std::string, double> psnr;
    psnr["blurry"] = Psnr(blurry, gt);
    psnr["n0"] = Psnr(RunNafNet(n0, blurry), gt);
    psnr["ng_proxy"] = Psnr(RunNafNet(ng, blurry, proxy), gt);
    psnr["ng_blurry"] = Psnr(RunNafNet(ng, blurry, blurry), gt);
    if (bootstrap)
      psnr["ng_bootstrap"] = Psnr(RunNafNet(ng, blurry, v.render.permute({1, 2, 0})), gt);
    psnr["proxy_input"] = Psnr(proxy, gt);
    Json row = {{"split", v.split}, {"scene", v.scene}, {"view", v.name}};
    for (const auto& [k, value] : psnr) {
      row[k] = value;
      sums["all"][k] += value;
      sums[v.split][k] += value;
    }
    counts["all"]++;
    counts[v.split]++;
    per_view.push_back(row);
  }
  Json mean = Json::object(), per_split = Json::object();
  for (const auto& [split, columns_sum] : sums) {
    Json m = Json::object();
    for (const auto& [k, value] : columns_sum) m[k] = value / counts[split];
    m["views"] = counts[split];
    (split == "all" ? mean : per_split[split]) = m;
  }
  *seconds = Seconds(start);
  return Json{{"rule", "every " + std::to_string(o.validation_every) +
                           "-th training view of each training scene (positions k-1, 2k-1, ... "
                           "of its sorted training views); test scenes are not read"},
              {"metric", "psnr (pooled MSE, float outputs clamped to [0,1], full images)"},
              {"columns", columns},
              {"mean", mean},
              {"per_split", per_split},
              {"per_view", per_view}};
}

int64_t ParameterCount(NafNetImpl& net) {
  int64_t n = 0;
  for (const at::Tensor& p : net.parameters()) n += p.numel();
  return n;
}

}  // namespace

// ---- Options -------------------------------------------------------------------------------

void ProxyRenderOptions::Check() const {
  CheckNonNegative(blur_sigma_max, "proxy.blur_sigma_max");
  CheckNonNegative(shift_max, "proxy.shift_max");
  CheckNonNegative(warp_max, "proxy.warp_max");
  CheckNonNegative(gain_max, "proxy.gain_max");
  CheckNonNegative(noise_std_max, "proxy.noise_std_max");
  WSNERF_USER_CHECK(blur_sigma_max <= 8 && gain_max < 1 && noise_std_max <= 0.5,
                    "proxy: blur_sigma_max must be <= 8, gain_max < 1, noise_std_max <= 0.5");
}

RenderInput ParseRenderInput(const std::string& name, const std::string& context) {
  if (name == "proxy") return RenderInput::kProxy;
  if (name == "bootstrap") return RenderInput::kBootstrap;
  throw UserError(context + " must be 'proxy' or 'bootstrap', got '" + name + "'");
}

const char* RenderInputName(RenderInput input) {
  return input == RenderInput::kBootstrap ? "bootstrap" : "proxy";
}

void DeblurTrainingOptions::Check() const {
  n0.Check();
  ng.Check();
  WSNERF_USER_CHECK(n0.in_channels == 3, "n0.in_channels must be 3 (the blurry image), got ",
                    n0.in_channels);
  WSNERF_USER_CHECK(ng.in_channels == 6, "ng.in_channels must be 6 ([blurry, render]), got ",
                    ng.in_channels);
  WSNERF_USER_CHECK(n0_steps >= 1 && ng_steps >= 1, "n0_steps and ng_steps must be >= 1");
  WSNERF_USER_CHECK(batch_size >= 1 && batch_size <= 1024, "batch_size must be in [1, 1024]");
  const int64_t multiple = std::max(n0.PadMultiple(), ng.PadMultiple());
  WSNERF_USER_CHECK(crop_size >= multiple && crop_size % multiple == 0,
                    "crop_size must be a positive multiple of ", multiple,
                    " (2^levels of the networks), got ", crop_size);
  WSNERF_USER_CHECK(
      std::isfinite(lr) && lr > 0 && std::isfinite(lr_floor) && lr_floor >= 0 && lr_floor <= lr,
      "need lr > 0 and 0 <= lr_floor <= lr");
  CheckNonNegative(weight_decay, "weight_decay");
  WSNERF_USER_CHECK(beta1 >= 0 && beta1 < 1 && beta2 >= 0 && beta2 < 1,
                    "beta1/beta2 must be in [0, 1)");
  CheckNonNegative(grad_clip_norm, "grad_clip_norm");
  WSNERF_USER_CHECK(validation_every >= 2, "validation_every must be >= 2");
  proxy.Check();
  WSNERF_USER_CHECK(bootstrap_trainer.is_object(), "bootstrap_trainer must be an object");
  WSNERF_USER_CHECK(checkpoint_every >= 0 && log_every >= 1,
                    "checkpoint_every must be >= 0 and log_every >= 1");
  WSNERF_USER_CHECK(progress_interval_s >= 0, "progress_interval_s must be >= 0");
  WSNERF_USER_CHECK(device == "cpu" || device == "cuda", "device must be 'cpu' or 'cuda'");
}

Json DeblurTrainingOptionsToJson(const DeblurTrainingOptions& o) {
  const ProxyRenderOptions& p = o.proxy;
  return Json{{"n0", NafNetOptionsToJson(o.n0)},
              {"ng", NafNetOptionsToJson(o.ng)},
              {"n0_steps", o.n0_steps},
              {"ng_steps", o.ng_steps},
              {"batch_size", o.batch_size},
              {"crop_size", o.crop_size},
              {"lr", o.lr},
              {"lr_floor", o.lr_floor},
              {"weight_decay", o.weight_decay},
              {"beta1", o.beta1},
              {"beta2", o.beta2},
              {"grad_clip_norm", o.grad_clip_norm},
              {"augment", o.augment},
              {"validation_every", o.validation_every},
              {"render_input", RenderInputName(o.render_input)},
              {"proxy",
               {{"blur_sigma_max", p.blur_sigma_max},
                {"shift_max", p.shift_max},
                {"warp_max", p.warp_max},
                {"gain_max", p.gain_max},
                {"noise_std_max", p.noise_std_max}}},
              {"bootstrap_trainer", o.bootstrap_trainer},
              {"checkpoint_every", o.checkpoint_every},
              {"log_every", o.log_every},
              {"progress_interval_s", o.progress_interval_s},
              {"device", o.device}};
}

void ReadDeblurTrainingOptions(const Json& json, const std::string& context,
                               DeblurTrainingOptions* o) {
  JsonObjectReader reader(json, context);
  if (reader.Has("n0")) ReadNafNetOptions(json.at("n0"), context + ": n0", &o->n0);
  if (reader.Has("ng")) ReadNafNetOptions(json.at("ng"), context + ": ng", &o->ng);
  reader.Skip("n0");
  reader.Skip("ng");
  reader.Read("n0_steps", &o->n0_steps);
  reader.Read("ng_steps", &o->ng_steps);
  reader.Read("batch_size", &o->batch_size);
  reader.Read("crop_size", &o->crop_size);
  reader.Read("lr", &o->lr);
  reader.Read("lr_floor", &o->lr_floor);
  reader.Read("weight_decay", &o->weight_decay);
  reader.Read("beta1", &o->beta1);
  reader.Read("beta2", &o->beta2);
  reader.Read("grad_clip_norm", &o->grad_clip_norm);
  reader.Read("augment", &o->augment);
  reader.Read("validation_every", &o->validation_every);
  {
    std::string input = RenderInputName(o->render_input);
    reader.Read("render_input", &input);
    o->render_input = ParseRenderInput(input, context + ": render_input");
  }
  {
    JsonObjectReader proxy = reader.Child("proxy");
    proxy.Read("blur_sigma_max", &o->proxy.blur_sigma_max);
    proxy.Read("shift_max", &o->proxy.shift_max);
    proxy.Read("warp_max", &o->proxy.warp_max);
    proxy.Read("gain_max", &o->proxy.gain_max);
    proxy.Read("noise_std_max", &o->proxy.noise_std_max);
    proxy.Finish();
  }
  if (reader.Has("bootstrap_trainer")) o->bootstrap_trainer = json.at("bootstrap_trainer");
  reader.Skip("bootstrap_trainer");
  reader.Read("checkpoint_every", &o->checkpoint_every);
  reader.Read("log_every", &o->log_every);
  reader.Read("progress_interval_s", &o->progress_interval_s);
  reader.Read("device", &o->device);
  reader.Finish();
}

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
    o.bootstrap_trainer = Json::parse(R"({
      "iterations": 150,
      "sampler": {"patch_size": 16, "num_patches": 4},
      "field": {"encoding": {"num_levels": 8, "log2_table_size": 14, "max_resolution": 512},
                "density_hidden_width": 32, "color_hidden_width": 32, "color_hidden_layers": 1},
      "render": {"max_samples_per_ray": 48, "stratified": true, "random_background": true},
      "occupancy": {"resolution": 32, "warmup_steps": 64, "update_every": 8},
      "lr_mlp_init": 2e-3, "lr_mlp_final": 2e-4,
      "checkpoint_every": 0, "log_every": 10, "probe_every": 0
    })");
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
    o.bootstrap_trainer = Json::parse(R"({
      "iterations": 300,
      "sampler": {"patch_size": 16, "num_patches": 8},
      "field": {"encoding": {"num_levels": 12, "log2_table_size": 16, "max_resolution": 1024},
                "color_hidden_layers": 1},
      "render": {"max_samples_per_ray": 48, "stratified": true, "random_background": true},
      "occupancy": {"resolution": 64, "warmup_steps": 64, "update_every": 16},
      "lr_mlp_init": 1e-2, "lr_mlp_final": 3e-3, "lr_grid_final": 3e-3,
      "checkpoint_every": 0, "log_every": 10, "probe_every": 0
    })");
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

void TrainDeblurRequest::Check() const {
  WSNERF_USER_CHECK(!data_dir.empty(), "train-deblur: --data is required");
  WSNERF_USER_CHECK(!out_dir.empty(), "train-deblur: --out is required");
  WSNERF_USER_CHECK(fs::is_directory(data_dir), data_dir, ": data folder not found");
  DeblurPreset(preset);
  if (!render_input.empty()) ParseRenderInput(render_input, "train-deblur: --render-input");
}

std::vector<std::string> FindDeblurTrainingScenes(const std::string& data_dir) {
  std::vector<std::string> scenes;
  std::error_code ec;
  std::vector<fs::path> splits;
  for (const auto& entry : fs::directory_iterator(data_dir, ec)) {
    if (entry.is_directory() && fs::is_directory(entry.path() / "train"))
      splits.push_back(entry.path());
  }
  std::sort(splits.begin(), splits.end());
  for (const fs::path& split : splits) {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(split / "train", ec)) {
      if (entry.is_directory() && fs::is_directory(entry.path() / "blur") &&
          fs::is_directory(entry.path() / "images_test")) {
        names.push_back(entry.path().filename().string());
      }
    }
    std::sort(names.begin(), names.end());
    for (const std::string& n : names) {
      scenes.push_back((split.filename() / "train" / n).string());
    }
  }
  WSNERF_USER_CHECK(!scenes.empty(), data_dir,
                    ": no training scenes (<split>/train/<scene>/ with blur/ and images_test/); "
                    "make them with `wsnerf generate`");
  return scenes;
}

Json ResolveDeblurConfig(const TrainDeblurRequest& request) {
  request.Check();
  Json options = DeblurTrainingOptionsToJson(DeblurPreset(request.preset));
  for (const std::string& assignment : request.overrides) {
    WSNERF_USER_CHECK(assignment.find('=') != std::string::npos, "--set '", assignment,
                      "': expected key=value");
    const std::string key = assignment.substr(0, assignment.find('='));
    ApplyOverride(&options, assignment, /*allow_new=*/key.rfind("bootstrap_trainer.", 0) == 0);
  }
  if (!request.render_input.empty()) options["render_input"] = request.render_input;
  DeblurTrainingOptions resolved;
  ReadDeblurTrainingOptions(options, "--set", &resolved);
  resolved.Check();
  if (resolved.render_input == RenderInput::kBootstrap) {
    // Complete the field options so that the hash covers everything the fit depends on.
    resolved.bootstrap_trainer =
        TrainerOptionsToJson(BootstrapTrainerOptions(resolved.bootstrap_trainer));
  }
  const std::string data_dir = fs::absolute(request.data_dir).lexically_normal().string();
  Json config = {{"command", kCommandName},
                 {"data_dir", data_dir},
                 {"scenes", FindDeblurTrainingScenes(data_dir)},
                 {"preset", request.preset},
                 {"seed", request.seed},
                 {"options", DeblurTrainingOptionsToJson(resolved)}};
  config["config_hash"] = Sha256Hex(config.dump());
  return config;
}

at::Tensor PsnrLoss(const at::Tensor& pred, const at::Tensor& gt) {
  const at::Tensor mse = (pred - gt).pow(2).mean({1, 2, 3});
  return (10.0 / std::log(10.0)) * at::log(mse + 1e-8).mean();
}

at::Tensor ProxyRender(const at::Tensor& sharp, const ProxyRenderOptions& o, uint64_t seed) {
  WSNERF_CHECK(sharp.dim() == 4 && sharp.size(1) == 3, "ProxyRender: expected [N,3,H,W]");
  const int64_t n = sharp.size(0), h = sharp.size(2), w = sharp.size(3);
  std::vector<at::Tensor> out;
  for (int64_t i = 0; i < n; ++i) {
    std::mt19937_64 rng(Mix(seed + static_cast<uint64_t>(i)));
    at::Tensor img = sharp.slice(0, i, i + 1).to(at::kFloat);
    // Smooth warp + global shift, in pixels, as a sampling grid (align_corners=false).
    at::Tensor coarse = at::empty({1, 2, 4, 4}, at::kFloat);
    auto acc = coarse.accessor<float, 4>();
    const double sx = Uniform(rng, -o.shift_max, o.shift_max);
    const double sy = Uniform(rng, -o.shift_max, o.shift_max);
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) {
        acc[0][0][a][b] = static_cast<float>(sx + Uniform(rng, -o.warp_max, o.warp_max));
        acc[0][1][a][b] = static_cast<float>(sy + Uniform(rng, -o.warp_max, o.warp_max));
      }
    }
    if (o.shift_max > 0 || o.warp_max > 0) {
      const at::Tensor disp = at::upsample_bilinear2d(coarse, {h, w}, /*align_corners=*/true);
      const at::Tensor xs = (at::arange(w, at::kFloat) + 0.5) * (2.0 / w) - 1.0;
      const at::Tensor ys = (at::arange(h, at::kFloat) + 0.5) * (2.0 / h) - 1.0;
      const at::Tensor gx = xs.view({1, w}).expand({h, w}) + disp[0][0] * (2.0 / w);
      const at::Tensor gy = ys.view({h, 1}).expand({h, w}) + disp[0][1] * (2.0 / h);
      const at::Tensor grid = at::stack({gx, gy}, -1).unsqueeze(0);
      img = at::grid_sampler(img, grid, /*bilinear*/ 0, /*border*/ 1, /*align_corners=*/false);
    }
    const double sigma = Uniform(rng, 0.0, o.blur_sigma_max);
    if (sigma > 0.05) {
      const int64_t radius =
          std::min<int64_t>(static_cast<int64_t>(std::ceil(3 * sigma)), std::min(h, w) / 2 - 1);
      if (radius >= 1) {
        const at::Tensor t = at::arange(-radius, radius + 1, at::kFloat);
        at::Tensor k = at::exp(-t * t / (2 * sigma * sigma));
        k = k / k.sum();
        const at::Tensor kx = k.view({1, 1, 1, -1}).expand({3, 1, 1, 2 * radius + 1}).contiguous();
        const at::Tensor ky = k.view({1, 1, -1, 1}).expand({3, 1, 2 * radius + 1, 1}).contiguous();
        img = at::reflection_pad2d(img, {radius, radius, radius, radius});
        img = at::conv2d(img, kx, c10::nullopt, at::IntArrayRef{1}, at::IntArrayRef{0},
                         at::IntArrayRef{1}, 3);
        img = at::conv2d(img, ky, c10::nullopt, at::IntArrayRef{1}, at::IntArrayRef{0},
                         at::IntArrayRef{1}, 3);
      }
    }
    at::Tensor gain = at::empty({1, 3, 1, 1}, at::kFloat);
    for (int c = 0; c < 3; ++c) {
      gain.view(-1)[c] = static_cast<float>(1.0 + Uniform(rng, -o.gain_max, o.gain_max));
    }
    img = img * gain;
    const double noise = Uniform(rng, 0.0, o.noise_std_max);
    if (noise > 0) {
      at::Generator gen = at::make_generator<at::CPUGeneratorImpl>(rng());
      img = img + at::normal(0.0, noise, img.sizes(), gen);
    }
    out.push_back(img.clamp(0.0, 1.0));
  }
  return at::cat(out, 0).to(sharp.scalar_type());
}

TrainDeblurOutcome TrainDeblur(const TrainDeblurRequest& request) {
  const Json config = ResolveDeblurConfig(request);
  const std::string hash = config.at("config_hash");
  const std::string dir = request.out_dir;
  TrainDeblurOutcome outcome;
  outcome.results_path = ResultsPath(dir);
  if (fs::exists(outcome.results_path)) {
    try {
      Json results = ReadJsonFile(outcome.results_path);
      if (results.value("config_hash", std::string()) == hash) {
        outcome.skipped = true;
        outcome.finished = true;
        outcome.results = results;
        return outcome;
      }
    } catch (const std::exception&) {
    }
  }
  if (fs::exists(ConfigPath(dir))) {
    std::string existing;
    try {
      existing = ReadJsonFile(ConfigPath(dir)).value("config_hash", std::string());
    } catch (const std::exception&) {
    }
    if (existing != hash) {
      WSNERF_USER_CHECK(request.overwrite, dir,
                        ": holds a train-deblur run with a different config "
                        "(hash ",
                        existing.substr(0, 12), " vs ", hash.substr(0, 12),
                        "); choose another --out or pass --overwrite to discard it");
      for (const char* name : {"checkpoints", "bootstrap", "telemetry.jsonl", "results.json",
                               "log.txt", "config.json", "n0.safetensors", "ng.safetensors"}) {
        fs::remove_all(fs::path(dir) / name);
      }
    }
  }
  CreateDirectories(dir);
  WriteJsonFile(ConfigPath(dir), config);
  SetLogFile((fs::path(dir) / "log.txt").string());
  struct LogFileReset {
    ~LogFileReset() { SetLogFile(""); }
  } log_reset;

  DeblurTrainingOptions options;
  ReadDeblurTrainingOptions(config.at("options"), ConfigPath(dir), &options);
  options.Check();
  const uint64_t seed = config.at("seed").get<uint64_t>();
  const auto total_start = Clock::now();
  const auto load_start = Clock::now();
  std::vector<std::string> scenes = config.at("scenes").get<std::vector<std::string>>();
  DeblurData data = LoadDeblurData(config.at("data_dir"), scenes, options.validation_every,
                                   options.render_input == RenderInput::kBootstrap);
  for (const DeblurView& v : data.views) {
    WSNERF_USER_CHECK(
        v.blurry.size(1) >= options.crop_size && v.blurry.size(2) >= options.crop_size, v.scene,
        "/", v.name, ": image ", v.blurry.size(2), "x", v.blurry.size(1),
        " is smaller than crop_size ", options.crop_size);
  }
  const double load_seconds = Seconds(load_start);
  LogInfo(
      "train-deblur: {} scenes, {} training / {} validation views, preset {}, render input {}, "
      "config {}",
      scenes.size(), data.train.size(), data.validation.size(), request.preset,
      RenderInputName(options.render_input), hash.substr(0, 12));

  // Initial weights from the seed (on a resume the checkpoint overwrites them).
  const at::Device device(options.device);
  at::manual_seed(seed);
  NafNet n0(options.n0);
  at::manual_seed(seed + 1);
  NafNet ng(options.ng);
  n0->to(device);
  ng->to(device);
  int64_t budget = request.stop_after_steps;
  StageSummary n0_summary =
      StageTrainer("n0", 0, *n0, options.n0_steps, 0, data, options, seed, dir, &budget).Run();
  if (!n0_summary.finished) return outcome;
  SaveNafNetWeights(*n0, WeightsPath(dir, "n0"));

  double bootstrap_seconds = 0;
  Json bootstrap = nullptr;
  if (options.render_input == RenderInput::kBootstrap) {
    bootstrap = BootstrapRenders(&data, *n0, options, seed, dir, &bootstrap_seconds);
  }
  StageSummary ng_summary = StageTrainer("ng", 1, *ng, options.ng_steps, options.n0_steps, data,
                                         options, seed, dir, &budget)
                                .Run();
  if (!ng_summary.finished) return outcome;
  SaveNafNetWeights(*ng, WeightsPath(dir, "ng"));

  double validation_seconds = 0;
  const Json validation = Validate(data, *n0, *ng, options, seed, &validation_seconds);
  const Json& mean = validation.at("mean");
  LogInfo(
      "train-deblur validation PSNR ({} views): blurry {:.2f}  N0 {:.2f}  Ng(proxy) {:.2f}  "
      "Ng(blurry as render) {:.2f} dB",
      mean.at("views").get<int>(), mean.at("blurry").get<double>(), mean.at("n0").get<double>(),
      mean.at("ng_proxy").get<double>(), mean.at("ng_blurry").get<double>());

  // The WS-NeRF reward's pristine NIQE model, fitted on the same training scenes' sharp GT.
  const std::string reward_model = (fs::path(dir) / kRewardNiqeModelFile).string();
  std::vector<std::string> scene_dirs;
  for (const std::string& scene : scenes) {
    scene_dirs.push_back((fs::path(config.at("data_dir").get<std::string>()) / scene).string());
  }
  Json reward = FitRewardNiqeModel(scene_dirs, reward_model);
  reward["file"] = reward_model;
  reward["sha256"] = Sha256File(reward_model);

  Json environment = EnvironmentJson(options.device);
  environment["threads"] = request.threads > 0 ? request.threads : NumThreads();
  const int64_t height = data.views.front().blurry.size(1),
                width = data.views.front().blurry.size(2);
  Json results = {
      {"command", kCommandName},
      {"config_hash", hash},
      {"data_dir", config.at("data_dir")},
      {"preset", request.preset},
      {"seed", seed},
      {"render_input", RenderInputName(options.render_input)},
      {"validation", validation},
      {"training",
       {{"n0", StageJson(n0_summary)},
        {"ng", StageJson(ng_summary)},
        {"loss", "psnr_loss (NAFNet PSNRLoss: -PSNR of the batch, dB)"},
        {"optimizer",
         {{"type", "adamw"},
          {"lr", options.lr},
          {"lr_floor", options.lr_floor},
          {"schedule", "cosine"},
          {"weight_decay", options.weight_decay},
          {"betas", {options.beta1, options.beta2}},
          {"grad_clip_norm", options.grad_clip_norm}}},
        {"bootstrap", bootstrap}}},
      {"sizes",
       {{"scenes", scenes.size()},
        {"train_views", data.train.size()},
        {"validation_views", data.validation.size()},
        {"image_size", {width, height}},
        {"crop_size", options.crop_size},
        {"batch_size", options.batch_size},
        {"n0_parameters", ParameterCount(*n0)},
        {"ng_parameters", ParameterCount(*ng)}}},
      {"weights",
       {{"n0", {{"file", WeightsPath(dir, "n0")}, {"sha256", Sha256File(WeightsPath(dir, "n0"))}}},
        {"ng", {{"file", WeightsPath(dir, "ng")}, {"sha256", Sha256File(WeightsPath(dir, "ng"))}}},
        {"reward_niqe_model", reward}}},
      {"timings",
       {{"load_seconds", load_seconds},
        {"n0_train_seconds", n0_summary.seconds},
        {"ng_train_seconds", ng_summary.seconds},
        {"bootstrap_seconds", bootstrap_seconds},
        {"validation_seconds", validation_seconds},
        {"session_seconds", Seconds(total_start)},
        {"peak_memory_bytes", PeakMemory()}}},
      {"environment", environment}};
  WriteJsonFile(outcome.results_path, results);  // last, atomically
  outcome.finished = true;
  outcome.results = results;
  return outcome;
}

DeblurExecutors LoadDeblurExecutors(const std::string& folder) {
  const std::string results_path = ResultsPath(folder), config_path = ConfigPath(folder);
  WSNERF_USER_CHECK(fs::exists(results_path) && fs::exists(config_path), folder,
                    ": not a finished train-deblur folder (no results.json/config.json); run "
                    "`wsnerf train-deblur --out ",
                    folder, "` to completion first");
  const Json config = ReadJsonFile(config_path);
  const Json results = ReadJsonFile(results_path);
  WSNERF_USER_CHECK(config.value("command", "") == kCommandName &&
                        results.value("config_hash", "") == config.value("config_hash", "-"),
                    folder,
                    ": results.json does not belong to its config.json (an unfinished "
                    "re-run?); run `wsnerf train-deblur` on it to completion");
  DeblurTrainingOptions options;
  ReadDeblurTrainingOptions(config.at("options"), config_path, &options);
  options.Check();
  DeblurExecutors out;
  out.n0 = NafNet(options.n0);
  out.ng = NafNet(options.ng);
  const Json n0 = LoadNafNetWeights(*out.n0, WeightsPath(folder, "n0"));
  const Json ng = LoadNafNetWeights(*out.ng, WeightsPath(folder, "ng"));
  for (const auto& [name, record] : {std::pair<std::string, Json>{"n0", n0}, {"ng", ng}}) {
    const std::string recorded = results["weights"][name].value("sha256", "");
    WSNERF_FILE_CHECK(recorded == record.at("sha256").get<std::string>(), WeightsPath(folder, name),
                      "sha256 differs from the one results.json "
                      "recorded (the file was replaced after training)");
  }
  out.n0->eval();
  out.ng->eval();
  out.record = Json{{"folder", fs::absolute(folder).lexically_normal().string()},
                    {"config_hash", config.at("config_hash")},
                    {"n0", n0},
                    {"ng", ng}};
  return out;
}

}  // namespace wsnerf
