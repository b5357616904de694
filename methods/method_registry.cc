#include "methods/method_registry.h"

#include "core/error.h"
#include "methods/guided_methods.h"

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

// WS-NeRF and its ablations: BAD-NeRF's blur formation (L_recon) plus the controller's guide.
MethodInfo WsNerfMethod(const std::string& name, const std::string& variant,
                        const std::string& summary) {
  return {name, summary,
          [](Json* trainer, Json* method_options) {
            (*trainer)["blur_model"] = true;
            (*trainer)["training_images"] = "blurry";
            (*method_options)["executors"] = "";
          },
          NoSceneRequirement,
          [variant](const Scene& scene, const TrainerOptions& options, const MethodContext& c) {
            return MakeWsNerfHooks(variant, scene, options, c);
          },
          [variant](const Json& method_options) {
            return ResolveWsNerfOptions(variant, method_options);
          }};
}

}  // namespace

const std::vector<MethodInfo>& Methods() {
  static const std::vector<MethodInfo> kMethods = {
      {"nerf", "Radiance field trained on the blurry views directly (no blur model)",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = false;
         (*trainer)["training_images"] = "blurry";
       },
       NoSceneRequirement, nullptr, nullptr},
      {"bad-nerf",
       "BAD-NeRF: learned exposure trajectories, n virtual cameras averaged in linear radiance, "
       "reconstruction loss only",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = true;
         (*trainer)["training_images"] = "blurry";
       },
       NoSceneRequirement, nullptr, nullptr},
      {"deblur-nerf",
       "Deblur-NeRF: deformable sparse kernel (per-view embedding + MLP: 5 rays per pixel with "
       "learned pixel and origin offsets, softmax weights, summed in linear radiance); test views "
       "from the unmodified rays",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = false;
         (*trainer)["blur_kernel"] = "dsk";
         (*trainer)["training_images"] = "blurry";
       },
       NoSceneRequirement, nullptr, nullptr},
      {"sharp-oracle",
       "Upper bound: trained on the sharp ground truth of the training views (images_test/)",
       [](Json* trainer, Json*) {
         (*trainer)["blur_model"] = false;
         (*trainer)["training_images"] = "sharp";
       },
       RequireSharpTrainingGt, nullptr, nullptr},
      {"deepdeblurrf",
       "DeepDeblurRF: field trained on 2D estimates D with 0.8 L1 + 0.2 (1 - SSIM) only; D = N0(B), "
       "refreshed by Ng([B, S]) between the 5 alternation cycles",
       [](Json* trainer, Json* method_options) {
         (*trainer)["blur_model"] = false;
         (*trainer)["training_images"] = "blurry";
         (*method_options)["executors"] = "";
       },
       NoSceneRequirement, MakeDeepDeblurRfHooks, ResolveDeepDeblurRfOptions},
      WsNerfMethod("ws-nerf", "full",
                   "WS-NeRF: blur model + world-state controller (DINOv2 + physical observer, Mamba "
                   "memory, gated fusion, MoE guide with texture mask, NR-IQA reward, damping)"),
      WsNerfMethod("ws-nerf/no-world-state", "no-world-state",
                   "WS-NeRF ablation: observation from the MSE between D and S only"),
      WsNerfMethod("ws-nerf/no-mamba", "no-mamba",
                   "WS-NeRF ablation: no temporal memory (h_t = O_t, H_t = tanh(W_o O_t))"),
      WsNerfMethod("ws-nerf/no-fusion", "no-fusion",
                   "WS-NeRF ablation: one expert, no mask (I_guide = D)"),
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
