#include "networks/deblur_bootstrap.h"

#include <filesystem>
#include <map>
#include <memory>
#include <vector>

#include "core/atomic_file.h"
#include "core/image.h"
#include "core/logging.h"
#include "core/safetensors.h"
#include "engine/trainer/trainer.h"
#include "metrics/psnr.h"
#include "networks/deblur_common.h"

namespace wsnerf::deblur {
namespace fs = std::filesystem;
namespace {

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

}  // namespace

TrainerOptions BootstrapTrainerOptions(const Json& json) {
  TrainerOptions options;
  ReadTrainerOptions(json, "train-deblur: bootstrap_trainer", &options);
  options.Check();
  return options;
}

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

}  // namespace wsnerf::deblur
