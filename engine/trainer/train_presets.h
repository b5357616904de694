#pragma once
// Training presets (embedded, so the binary needs no data files): the trainer section of a run's
// config for `tiny` (CI, 128x96 scenes, seconds), `quick` (the main job, 192x128 scenes,
// minutes per run on 2 cores) and `paper` (the paper's setting: 200k iterations, 4096 rays,
// full-size hash grid). A preset lists only the values it changes from TrainerOptions'
// defaults; the resolved config.json of a run holds every value.

#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

const std::vector<std::string>& TrainPresetNames();
// Partial trainer JSON of a preset; UserError listing the names for an unknown one.
Json TrainPreset(const std::string& name);

}  // namespace wsnerf
