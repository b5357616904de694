// wsnerf train-deblur: trains the 2D executors N0 and Ng (NAFNet) on the generator's training
// scenes into a run folder (networks/deblur_training.h): config.json, checkpoints/,
// telemetry.jsonl, log.txt, n0.safetensors, ng.safetensors and results.json (last, atomic).
// A folder whose results.json has the same config hash is done; an interrupted run resumes.

#include <cstdio>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "networks/deblur_training.h"

namespace wsnerf {

int RunTrainDeblurCommand(int argc, char** argv) {
  CLI::App app(
      "Train the NAFNet executors N0 (blurry -> sharp) and Ng ([blurry, render] -> sharp) "
      "on the training scenes of `wsnerf generate` output",
      argv[0]);
  TrainDeblurRequest request;
  int threads = 0;
  app.add_option("--data", request.data_dir,
                 "Generator output (DATA/<split>/train/<scene>/ with blur/ and images_test/)")
      ->required();
  app.add_option("--out", request.out_dir, "Run folder")->required();
  app.add_option("--preset", request.preset, "tiny | quick | paper")->capture_default_str();
  app.add_option("--set", request.overrides,
                 "Override an option, e.g. --set n0_steps=500 --set ng.width=64 "
                 "--set proxy.noise_std_max=0.01");
  app.add_option("--render-input", request.render_input,
                 "Ng's render input while training: proxy (degraded GT, default) | bootstrap "
                 "(renders of radiance fields fitted to N0's outputs)");
  app.add_option("--seed", request.seed, "Seed")->capture_default_str();
  app.add_flag("--overwrite", request.overwrite,
               "Discard a run folder that holds a different configuration");
  AddThreadsOption(app, &threads);
  return ParseAndRun(app, argc, argv, [&] {
    ApplyThreads(threads);
    request.threads = threads;
    const TrainDeblurOutcome outcome = TrainDeblur(request);
    if (outcome.skipped) {
      std::printf("done already: %s (config hash matches)\n", outcome.results_path.c_str());
    }
    const Json& mean = outcome.results.at("validation").at("mean");
    std::printf(
        "validation PSNR over %d held-out views: blurry %.2f  N0 %.2f  Ng(proxy render) "
        "%.2f  Ng(blurry as render) %.2f",
        mean.at("views").get<int>(), mean.at("blurry").get<double>(), mean.at("n0").get<double>(),
        mean.at("ng_proxy").get<double>(), mean.at("ng_blurry").get<double>());
    if (mean.contains("ng_bootstrap")) {
      std::printf("  Ng(bootstrap render) %.2f", mean.at("ng_bootstrap").get<double>());
    }
    std::printf(" dB\nresults: %s\n", outcome.results_path.c_str());
    return kExitOk;
  });
}

}  // namespace wsnerf
