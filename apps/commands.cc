#include "apps/commands.h"

namespace wsnerf {

const std::vector<Command>& Commands() {
  // SPEC section 9 order. A subcommand appears here only when the library behind it is built
  // (WSNERF_HAVE_<FOLDER> comes from apps/CMakeLists.txt).
  static const std::vector<Command> kCommands = {
      {"help", "List the subcommands, or show one's options: wsnerf help <name>", RunHelpCommand},
      {"version", "Versions of wsnerf and its libraries, BLAS, threads, device, colmap",
       RunVersionCommand},
#ifdef WSNERF_HAVE_DATASETS
      {"generate", "Generate BlurRF-like scenes (motion, defocus, sb, real) with exact poses",
       RunGenerateCommand},
#endif
#ifdef WSNERF_HAVE_DATASETS
      {"colmap", "Estimate poses with COLMAP; --gt reports ATE after a Sim(3) fit", RunColmapCommand},
#endif
#ifdef WSNERF_HAVE_METRICS
      {"niqe-fit", "Fit a NIQE pristine model from a folder of sharp images", RunNiqeFitCommand},
#endif
#ifdef WSNERF_HAVE_NETWORKS
      {"train-deblur", "Train the NAFNet executors N0 and Ng on the generator's training scenes",
       RunTrainDeblurCommand},
#endif
#ifdef WSNERF_HAVE_METHODS
      {"train", "Train a method (nerf, bad-nerf, sharp-oracle, ...) on a scene into a run directory",
       RunTrainCommand},
#endif
#ifdef WSNERF_HAVE_METHODS
      {"render", "Render the test or training views of a trained run", RunRenderCommand},
#endif
#ifdef WSNERF_HAVE_METRICS
      {"eval", "Evaluate renders vs ground truth under a metric protocol (blurrf, real, ...)",
       RunEvalCommand},
#endif
#ifdef WSNERF_HAVE_REPORTS
      {"bench", "Run a matrix of jobs (skips done ones; --jobs N locally, --slurm for clusters)",
       RunBenchCommand},
      {"tables", "Render Table I/II (md, tex, csv) from run directories", RunTablesCommand},
      {"regress", "Compare runs with a committed baseline per metric and cell (exit 1 if worse)",
       RunRegressCommand},
      {"report", "Write a self-contained HTML report (tables, plots, test views) from run directories",
       RunReportCommand},
#endif
#ifdef WSNERF_HAVE_BASELINES_ADAPTERS
      {"adapter", "Run an external method's official code: export | run | import | all | list",
       RunAdapterCommand},
#endif
#ifdef WSNERF_HAVE_PLOT
      {"plot", "Plot a run's telemetry.jsonl against step into a PNG (PLplot)", RunPlotCommand},
#endif
      {"models", "List the weight files found in --models DIR (or $WSNERF_MODELS) with sha256",
       RunModelsCommand},
      {"quick", "The main job: run every available stage of the quick preset", RunQuickCommand},
  };
  return kCommands;
}

const Command* FindCommand(const std::string& name) {
  for (const Command& command : Commands()) {
    if (name == command.name) return &command;
  }
  return nullptr;
}

}  // namespace wsnerf
