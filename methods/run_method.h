#pragma once
// One training job end to end (`wsnerf train`, the matrix runner): resolve the config (preset ->
// method -> --set overrides), hash it, skip the job when <out>/results.json holds the same hash,
// train (resuming from the run's checkpoint), render the test views to renders/test/<view>.png,
// evaluate them with the protocol (default `blurrf`: the saved 8-bit PNGs against the GT PNGs)
// and write results.json last and atomically. Run directory layout: SPEC section 2.

#include <cstdint>
#include <string>
#include <vector>

#include "core/json_config.h"
#include "core/run_folder.h"

namespace wsnerf {

struct RunRequest {
  std::string method;                  // registry name (methods/method_registry.h)
  std::string scene_dir;               // a scene folder ReadScene understands
  std::string out_dir;                 // the run directory
  std::string preset = "tiny";         // training preset (engine/trainer/train_presets.h)
  std::vector<std::string> overrides;  // "a.b=value"; keys outside the config's top level
                                       // are taken as trainer keys ("iterations=10")
  uint64_t seed = 0;
  std::string dataset;                 // recorded name; default: the scene folder's parent name
  std::string models_dir;              // --models DIR (resolved with $WSNERF_MODELS)
  // "auto": blurrf when every test view has a GT image, else real (no-reference metrics).
  std::string protocol = "auto";
  int threads = 0;                     // recorded in the environment block
  bool overwrite = false;              // discard a run directory that holds another config
  // Move a run of another config into DIR/superseded/<its hash>/ and start afresh (what the
  // runner does: a changed matrix or preset retrains the cell and keeps the old run).
  bool supersede = false;
  void Check() const;
};

// The resolved config.json content (without "config_hash"); reads only the scene's metadata.
// Its hash (ConfigHash), the done check (RunIsDone) and kSupersededFolder: core/run_folder.h.
Json ResolveRunConfig(const RunRequest& request);

struct RunOutcome {
  bool skipped = false;       // results.json with the same hash existed
  std::string results_path;
  Json results;
};

RunOutcome RunMethod(const RunRequest& request);

// Renders views of a finished (or checkpointed) run: "test" views at their poses, or "train"
// views as their sharp estimates (middle virtual camera), as 8-bit PNG into out_dir (default
// <run>/renders/<split>). Returns the written paths.
std::vector<std::string> RenderRun(const std::string& run_dir, const std::string& split,
                                   const std::string& out_dir);

// Peak resident memory of this process in bytes (getrusage).
int64_t PeakMemoryBytes();

}  // namespace wsnerf
