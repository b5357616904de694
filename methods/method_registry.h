#pragma once
// The method registry (SPEC sections 1 and 6): each method or ablation is a named configuration
// of the engine (engine/), i.e. a change to the resolved trainer config plus optional TrainerHooks.
// Registered here: nerf, bad-nerf, deblur-nerf, sharp-oracle; with the controller library
// deepdeblurrf, WS-NeRF and its ablations. A method joins by adding a row to Methods()
// (methods/method_registry.cc).

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/json_config.h"
#include "core/scene.h"
#include "engine/trainer/train_options.h"
#include "engine/trainer/trainer_hooks.h"

namespace wsnerf {

// What a method's hooks may need besides the scene and options.
struct MethodContext {
  std::string models_dir;  // resolved --models DIR ("" when none)
  uint64_t seed = 0;
  Json method_options = Json::object();  // config.json "method_options" (after --set)
};

struct MethodInfo {
  std::string name;
  std::string summary;
  // Edits the trainer section of the config (before the user's --set overrides apply), and may
  // add defaults to "method_options".
  std::function<void(Json* trainer, Json* method_options)> configure;
  // Rejects scenes the method cannot run on (UserError naming the scene and the reason).
  std::function<void(const Scene& scene)> check_scene;
  // Hooks for the trainer (null: plain reconstruction loss).
  std::function<std::shared_ptr<TrainerHooks>(const Scene&, const TrainerOptions&,
                                              const MethodContext&)>
      make_hooks;
  // method_options (after --set) with every option the hooks read at the value they will use,
  // defaults included, so that config.json and its hash change when a default does (a folder
  // trained under the old default is then not taken as done). Null: kept as given.
  std::function<Json(const Json& method_options)> resolve_options;
};

const std::vector<MethodInfo>& Methods();
// UserError listing the known names when `name` is not registered.
const MethodInfo& FindMethod(const std::string& name);

}  // namespace wsnerf
