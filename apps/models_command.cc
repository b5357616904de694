#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/error.h"
#include "core/sha256.h"
#include "core/weights.h"
#ifdef WSNERF_HAVE_METRICS
#include "metrics/niqe_bundled_model.h"
#endif

namespace wsnerf {

int RunModelsCommand(int argc, char** argv) {
  CLI::App app("List the weight files wsnerf knows and whether they were found", argv[0]);
  std::string models;
  app.add_option("--models", models, "Folder with weight files (default: $WSNERF_MODELS)");
  return ParseAndRun(app, argc, argv, [&] {
    const std::string dir = ResolveModelsDir(models);
    if (!dir.empty()) {
      std::error_code ec;
      WSNERF_USER_CHECK(std::filesystem::is_directory(dir, ec), "--models '", dir,
                        "': not a folder");
    }
    std::printf("models folder: %s\n", dir.empty() ? "(none: pass --models DIR or set WSNERF_MODELS)"
                                                    : dir.c_str());
    for (const KnownWeight& weight : KnownWeights()) {
      const auto path = FindWeightFile(dir, weight.file_name);
      std::printf("  %-28s %-8s %s\n    %s\n", weight.file_name, path ? "found" : "absent",
                  path ? Sha256File(*path).c_str() : "", weight.used_by);
    }
#ifdef WSNERF_HAVE_METRICS
    // NIQE needs no learned weights: its official pristine model ships with the sources.
    const auto niqe = BundledNiqeModelPath();
    std::printf("  NIQE without niqe_modelparameters.mat here: %s\n",
                niqe ? ("the shipped official model " + *niqe).c_str() : "absent (not shipped)");
#endif
    std::printf("Make these files with tools/export_weights.py (see tools/README.md).\n");
    return kExitOk;
  });
}

}  // namespace wsnerf
