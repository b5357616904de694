#include "networks/reward_model.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "metrics/niqe.h"

namespace wsnerf {
namespace fs = std::filesystem;

Json FitGeneratedNiqeModel(const std::vector<std::string>& training_scene_dirs,
                           const std::string& out_path, const std::string& purpose) {
  std::vector<std::string> images;
  for (const std::string& scene : training_scene_dirs) {
    const fs::path sharp = fs::path(scene) / "images_test";
    if (!fs::is_directory(sharp)) continue;
    for (const auto& entry : fs::directory_iterator(sharp)) {
      if (entry.path().extension() == ".png") images.push_back(entry.path().string());
    }
  }
  WSNERF_USER_CHECK(!images.empty(), "reward model: no sharp training images (images_test/*.png) "
                    "in the ", training_scene_dirs.size(), " training scene(s)");
  std::sort(images.begin(), images.end());
  NiqeFitOptions options;
  options.block_size = kRewardNiqeBlockSize;
  const NiqeFitResult fit = FitNiqeModel(images, options);
  const Json info = {{"purpose", purpose},
                     {"fitted_on", "the sharp GT of the generator's training scenes"},
                     {"images", fit.images},
                     {"patches_total", fit.patches_total},
                     {"patches_kept", fit.patches_kept},
                     {"block_size", kRewardNiqeBlockSize}};
  WriteNiqeModelJson(out_path, fit.model, info);
  return info;
}

Json FitRewardNiqeModel(const std::vector<std::string>& training_scene_dirs,
                        const std::string& out_path) {
  return FitGeneratedNiqeModel(training_scene_dirs, out_path,
                               "WS-NeRF reward (pooled -NIQE of probe renders)");
}

}  // namespace wsnerf
