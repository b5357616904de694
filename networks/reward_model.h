#pragma once
// The pristine NIQE model of the WS-NeRF reward, fitted at a small block size on the sharp GT of
// the generator's training scenes (the NIQE paper's procedure, metrics/niqe.h FitNiqeModel).
// Why: at the quick and tiny presets' image sizes the official 96-pixel model is inverted on our
// scenes (blurry views score better than sharp ones, measured in the 0.2 note of
// metrics/README.md), while a model fitted at 32-pixel blocks on our own sharp images orders
// sharp > sigma 0.5 > 1 > 2 blur on every probe set. `wsnerf train-deblur` writes it beside the
// executors, so everything learned from the training split lives in one folder.

#include <string>

#include "core/json_config.h"

namespace wsnerf {

constexpr int kRewardNiqeBlockSize = 32;
constexpr const char* kRewardNiqeModelFile = "niqe_reward_b32.json";

// Fits a kRewardNiqeBlockSize model on DATA/<split>/train/<scene>/images_test/*.png (every
// given training scene) and writes it atomically to out_path (JSON whose "info" holds
// `purpose`, the fit's counts and "fitted_on"); returns that record.
Json FitGeneratedNiqeModel(const std::vector<std::string>& training_scene_dirs,
                           const std::string& out_path, const std::string& purpose);
// The reward's model: FitGeneratedNiqeModel with its purpose.
Json FitRewardNiqeModel(const std::vector<std::string>& training_scene_dirs,
                        const std::string& out_path);

}  // namespace wsnerf
