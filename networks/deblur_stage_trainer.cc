#include "networks/deblur_stage_trainer.h"

#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adamw.h>

#include <algorithm>
#include <filesystem>
#include <memory>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/progress.h"
#include "engine/trainer/checkpoint.h"
#include "engine/trainer/telemetry.h"
#include "networks/deblur_augment.h"
#include "networks/deblur_common.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace deblur {
namespace {

std::string StageCheckpointPath(const std::string& dir, const std::string& stage) {
  return (fs::path(dir) / "checkpoints" / (stage + ".pt")).string();
}

double CosineLr(const DeblurTrainingOptions& o, int64_t step, int64_t total) {
  const double t = static_cast<double>(step) / static_cast<double>(std::max<int64_t>(total, 1));
  return o.lr_floor + 0.5 * (o.lr - o.lr_floor) * (1.0 + std::cos(M_PI * t));
}

}  // namespace

Json StageJson(const StageSummary& s) {
  auto number = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"steps", s.steps},
              {"resumed_from", s.resumed_from},
              {"seconds", s.seconds},
              {"first_loss", number(s.first_loss)},
              {"last_loss", number(s.last_loss)}};
}

StageSummary StageTrainer::Run() {
  const at::Device device(o_.device);
  torch::optim::AdamW optimizer(net_.parameters(), torch::optim::AdamWOptions(o_.lr)
                                                       .betas({o_.beta1, o_.beta2})
                                                       .weight_decay(o_.weight_decay)
                                                       .eps(1e-8));
  StageSummary summary;
  const std::string checkpoint = StageCheckpointPath(dir_, stage_);
  int64_t step = Resume(checkpoint, optimizer, &summary);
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
      progress.Update(step,
                      fmt::format("loss {:.3f} (train PSNR {:.2f} dB) lr {:.2e}", mean, -mean, lr));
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

int64_t StageTrainer::Resume(const std::string& checkpoint, torch::optim::Optimizer& optimizer,
                             StageSummary* summary) {
  if (!fs::exists(checkpoint)) return 0;
  CheckpointData state = LoadCheckpoint(checkpoint, &optimizer);
  LoadModuleState(net_, "", state.tensors);
  const int64_t step = state.step;
  summary->resumed_from = step;
  summary->seconds = state.meta.value("seconds", 0.0);
  if (state.meta.contains("first_loss")) summary->first_loss = state.meta["first_loss"];
  if (state.meta.contains("last_loss")) summary->last_loss = state.meta["last_loss"];
  window_sum_ = state.meta.value("window_sum", 0.0);
  window_count_ = state.meta.value("window_count", int64_t{0});
  LogInfo("{}: resuming {} from step {} of {}", dir_, stage_, step, steps_);
  return step;
}

void StageTrainer::Save(const std::string& path, const torch::optim::Optimizer& optimizer,
                        int64_t step, double seconds, const StageSummary& summary) {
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

}  // namespace deblur

at::Tensor PsnrLoss(const at::Tensor& pred, const at::Tensor& gt) {
  const at::Tensor mse = (pred - gt).pow(2).mean({1, 2, 3});
  return (10.0 / std::log(10.0)) * at::log(mse + 1e-8).mean();
}

}  // namespace wsnerf
