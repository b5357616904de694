#include "methods/method_registry.h"

#include "core/error.h"

namespace wsnerf {
namespace {

void NoSceneRequirement(const Scene&) {}

// sharp-oracle trains on images_test/ (sharp GT of the training views): only where it exists.
void RequireSharpTrainingGt(const Scene& scene) {
  std::vector<std::string> missing;
  for (int index : scene.TrainIndices()) {
    if (scene.views[index].sharp_path.empty()) missing.push_back(scene.views[index].name);
  }
  WSNERF_USER_CHECK(missing.empty(), "scene ", scene.root, ": method 'sharp-oracle' trains on the "
                    "sharp ground truth of the training views (images_test/), which ",
                    missing.size(), " of ", scene.TrainIndices().size(),
                    " training views lack (first: '", missing.empty() ? "" : missing[0],
                    "'); it runs only on scenes with that ground truth (generated scenes, "
                    "Deblur-NeRF synthetic)");
}

}  // namespace

const std::vector<MethodInfo>& Methods() {
  static const std::vector<MethodInfo> kMethods = {
      {"nerf", "Radiance field trained on the blurry views directly (no blur model)",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = false;
         (*trainer)["training_images"] = "blurry";
       },
       NoSceneRequirement, nullptr},
      {"bad-nerf",
       "BAD-NeRF: learned exposure trajectories, n virtual cameras averaged in linear radiance, "
       "reconstruction loss only",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = true;
         (*trainer)["training_images"] = "blurry";
       },
       NoSceneRequirement, nullptr},
      {"sharp-oracle",
       "Upper bound: trained on the sharp ground truth of the training views (images_test/)",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = false;
         (*trainer)["training_images"] = "sharp";
       },
       RequireSharpTrainingGt, nullptr},
  };
  return kMethods;
}

const MethodInfo& FindMethod(const std::string& name) {
  std::string known;
  for (const MethodInfo& method : Methods()) {
    if (method.name == name) return method;
    known += (known.empty() ? "" : ", ") + method.name;
  }
  throw UserError("unknown method '" + name + "'; known methods: " + known);
}

}  // namespace wsnerf
