// wsnerf train: trains one method on one scene into a run directory (SPEC section 2): config.json,
// checkpoints/, telemetry.jsonl, log.txt, renders/test/<view>.png and results.json (last,
// atomic). A run whose results.json has the same config hash is skipped; an interrupted run
// resumes from its checkpoint.

#include <cstdio>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "engine/trainer/train_presets.h"
#include "engine/trainer/trainer.h"
#include "methods/method_registry.h"
#include "methods/run_method.h"

namespace wsnerf {

int RunTrainCommand(int argc, char** argv) {
  std::string methods;
  for (const MethodInfo& m : Methods()) methods += (methods.empty() ? "" : " | ") + m.name;
  CLI::App app("Train a radiance-field method on a scene and evaluate its test views", argv[0]);
  RunRequest request;
  int threads = 0;
  app.add_option("--method", request.method, methods)->required();
  app.add_option("--scene", request.scene_dir, "Scene folder (BlurRF, LLFF, transforms.json)")
      ->required();
  app.add_option("--out", request.out_dir, "Run directory")->required();
  app.add_option("--preset", request.preset, "Training preset: tiny | quick | paper")
      ->capture_default_str();
  app.add_option("--set", request.overrides,
                 "Override a config value, e.g. --set iterations=500 --set "
                 "trajectory.num_virtual_cameras=5 (trainer keys may omit 'trainer.')");
  app.add_option("--seed", request.seed, "Seed")->capture_default_str();
  app.add_option("--dataset", request.dataset, "Dataset name recorded (default: parent folder)");
  app.add_option("--protocol", request.protocol, "auto | blurrf | nerfbaselines | real")
      ->capture_default_str();
  app.add_option("--models", request.models_dir, "Folder with weight files (default: $WSNERF_MODELS)");
  app.add_flag("--overwrite", request.overwrite,
               "Discard a run directory that holds a different configuration");
  app.add_flag("--supersede", request.supersede,
               "Move a run of a different configuration into DIR/superseded/<hash>/ and train "
               "afresh");
  AddThreadsOption(app, &threads);
  return ParseAndRun(app, argc, argv, [&] {
    ApplyThreads(threads);
    request.threads = threads;
    RunOutcome outcome;
    try {
      outcome = RunMethod(request);
    } catch (const TrainingDivergedError& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return kExitInternalError;
    }
    if (outcome.skipped) {
      std::printf("done already: %s (config hash matches)\n", outcome.results_path.c_str());
    }
    const Json& r = outcome.results;
    std::printf("%s on %s: protocol %s", r.value("method", "").c_str(),
                r.value("scene", "").c_str(), r.value("protocol", "").c_str());
    for (auto it = r["mean"].begin(); it != r["mean"].end(); ++it) {
      std::printf("  %s %s", it.key().c_str(), it.value().dump().c_str());
    }
    std::printf("\nresults: %s\n", outcome.results_path.c_str());
    return kExitOk;
  });
}

}  // namespace wsnerf
