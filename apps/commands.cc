#include "apps/commands.h"

namespace wsnerf {

const std::vector<Command>& Commands() {
  // SPEC section 9 order. A subcommand appears here only once it is built.
  static const std::vector<Command> kCommands = {
      {"help", "List the subcommands, or show one's options: wsnerf help <name>", RunHelpCommand},
      {"version", "Versions of wsnerf and its libraries, BLAS, threads, device, colmap",
       RunVersionCommand},
      {"generate", "Generate BlurRF-like scenes (motion, defocus, sb, real) with exact poses",
       RunGenerateCommand},
      {"colmap", "Estimate poses with COLMAP; --gt reports ATE after a Sim(3) fit", RunColmapCommand},
      {"niqe-fit", "Fit a NIQE pristine model from a folder of sharp images", RunNiqeFitCommand},
      {"eval", "Evaluate renders vs ground truth under a metric protocol (blurrf, real, ...)",
       RunEvalCommand},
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
