#pragma once
// One train-deblur stage (N0 or Ng): NAFNet's GoPro recipe (PSNR loss, AdamW, cosine schedule,
// gradient clipping) over MakeBatch's crops, checkpointed into OUT/checkpoints/<stage>.pt so
// that a killed session resumes to the same weights. Internal to networks/.

#include <cmath>
#include <cstdint>
#include <string>

#include "core/json_config.h"
#include "networks/deblur_data.h"
#include "networks/deblur_training.h"
#include "networks/nafnet.h"

namespace torch::optim {
class Optimizer;
}

namespace wsnerf::deblur {

struct StageSummary {
  int64_t steps = 0;
  int64_t resumed_from = -1;
  double seconds = 0;
  double first_loss = NAN, last_loss = NAN;  // means over the first / last log window
  bool finished = false;
};
// results.json's record of a stage (non-finite losses as null).
Json StageJson(const StageSummary& summary);

class StageTrainer {
 public:
  // stage: "n0" or "ng" (file names, messages); stage_id: its random stream. telemetry_offset:
  // the steps of the stages before it (telemetry.jsonl numbers the steps of all stages).
  // session_budget: optimizer steps left to this session, shared by the stages (-1 =
  // unlimited); at 0 the stage stops as a kill would, writing nothing more.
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

  StageSummary Run();

 private:
  // Loads the stage's checkpoint when there is one; returns the step to go on from.
  int64_t Resume(const std::string& path, torch::optim::Optimizer& optimizer,
                 StageSummary* summary);
  void Save(const std::string& path, const torch::optim::Optimizer& optimizer, int64_t step,
            double seconds, const StageSummary& summary);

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

}  // namespace wsnerf::deblur
