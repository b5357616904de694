#pragma once
// train-deblur's data: the blurry/sharp pairs of the generator's training scenes, split into
// training and held-out validation views. Internal to networks/.

#include <ATen/ATen.h>

#include <string>
#include <vector>

#include "core/scene.h"

namespace wsnerf::deblur {

struct DeblurView {
  std::string split, scene, name;  // scene: relative folder, e.g. "motion/train/scene000"
  at::Tensor blurry, sharp;        // [3,H,W] sRGB
  at::Tensor render;               // [3,H,W] bootstrap render (undefined otherwise)
  bool validation = false;
};

struct DeblurData {
  std::vector<DeblurView> views;
  std::vector<int> train, validation;  // indices into views
  std::vector<Scene> scenes;           // as read (bootstrap trains on them)
  std::vector<std::string> scene_names;
  std::vector<std::vector<int>> scene_views;  // per scene: view index per training slot
};

// Reads every training view of `scenes` (folders relative to data_dir); every
// validation_every-th one of a scene is held out. UserError when a view lacks its sharp GT or
// no view is left on either side.
DeblurData LoadDeblurData(const std::string& data_dir, const std::vector<std::string>& scenes,
                          int validation_every, bool need_poses);
// UserError naming the first view smaller than a crop.
void CheckCropsFit(const DeblurData& data, int crop_size);

}  // namespace wsnerf::deblur
