// `wsnerf quick`: the README's main job (reports/quick_job.h). Without the reports library
// (WSNERF_FOLDERS leaving it out) the subcommand says so instead of faking a run.

#include <cstdio>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"

#ifdef WSNERF_HAVE_REPORTS
#include "reports/quick_job.h"
#endif

namespace wsnerf {

int RunQuickCommand(int argc, char** argv) {
  CLI::App app("The main job: generate the quick preset, train every native method on it, "
               "evaluate, and render Table I/II",
               argv[0]);
#ifdef WSNERF_HAVE_REPORTS
  QuickJobOptions options;
#ifdef WSNERF_SOURCE_DIR
  options.paper_tables = std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json";
#endif
  app.add_option("--preset", options.preset, "Data and training preset: quick (default) or tiny (CI)")
      ->check(CLI::IsMember({"tiny", "quick"}))->capture_default_str();
  app.add_option("--out", options.out_dir, "Output folder (data/, runs/, tables/)")
      ->capture_default_str();
  app.add_option("--matrix", options.matrix_path,
                 "Matrix JSON to run instead of the embedded default (roots relative to --out)");
  app.add_option("--seed", options.data_seed, "Seed of the generated data")->capture_default_str();
  app.add_option("--jobs", options.jobs, "Training jobs at once")->capture_default_str();
  app.add_option("--models", options.models_dir, "Folder with weight files (LPIPS, ARNIQA, ...)");
  return ParseAndRun(app, argc, argv, [&]() -> int {
    const QuickJobResult result = RunQuickJob(options);
    if (result.jobs_failed > 0) {
      std::fprintf(stderr, "%d of %d job(s) failed; their logs are named above\n",
                   result.jobs_failed, result.jobs_total);
      return kExitInternalError;
    }
    return kExitOk;
  });
#else
  return ParseAndRun(app, argc, argv, [&]() -> int {
    std::printf("NOT AVAILABLE: the reports library is not built; `wsnerf quick` needs it.\n");
    return kExitOk;
  });
#endif
}

}  // namespace wsnerf
