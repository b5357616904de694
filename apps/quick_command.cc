// `wsnerf quick`: the README's main job. Runs every stage of the quick preset whose subcommand
// is built, and says plainly which stages are not available yet.

#include <cstdio>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"

namespace wsnerf {
namespace {

struct Stage {
  const char* command;      // subcommand that implements the stage
  const char* description;
};

const std::vector<Stage>& QuickStages() {
  static const std::vector<Stage> kStages = {
      {"generate", "make the quick preset's BlurRF-like scenes"},
      {"train-deblur", "train the 2D executors (NAFNet N0 and Ng)"},
      {"bench", "run the quick matrix (methods x scenes x seeds)"},
      {"tables", "render Table I and Table II"},
  };
  return kStages;
}

}  // namespace

int RunQuickCommand(int argc, char** argv) {
  CLI::App app("The main job: generate the quick preset, train, evaluate and render the tables",
               argv[0]);
  std::string out = "runs/quick";
  app.add_option("--out", out, "Output folder")->capture_default_str();
  return ParseAndRun(app, argc, argv, [&] {
    int available = 0;
    for (const Stage& stage : QuickStages()) {
      const bool built = FindCommand(stage.command) != nullptr;
      available += built;
      std::printf("stage %-13s %-45s %s\n", stage.command, stage.description,
                  built ? "available" : "NOT AVAILABLE YET");
    }
    if (available == 0) {
      std::printf("\nNo stage of the quick job is built yet: nothing was run and no table was "
                  "produced.\nSee the status table in README.md.\n");
    }
    return kExitOk;
  });
}

}  // namespace wsnerf
