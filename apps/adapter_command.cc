// wsnerf adapter: runs an external method's official code on one of our scenes
// (baselines_adapters/): export the scene in its layout, run its command, import and evaluate its
// test renders into a run directory that `tables`, `report` and `regress` read like native runs.

#include <cstdio>

#include "apps/cli.h"
#include "apps/commands.h"
#include "baselines_adapters/adapter.h"
#include "core/weights.h"

namespace wsnerf {

int RunAdapterCommand(int argc, char** argv) {
  CLI::App app("Run an external method's official code on a scene: export | run | import | all "
               "(export -> run -> import, skipping finished steps) | list (the known specs).\n"
               "The repository comes from --repo, else $WSNERF_REPO_<NAME> (e.g. "
               "WSNERF_REPO_DEBLUR_NERF), else the spec's default; Python from --python, else "
               "$WSNERF_PYTHON_<NAME>, $WSNERF_PYTHON, /usr/bin/python3 (else python3 on PATH)",
               argv[0]);
  std::string action;
  AdapterJob job;
  int threads = 0;
  app.add_option("action", action, "export | run | import | all | list")
      ->required()
      ->check(CLI::IsMember({"export", "run", "import", "all", "list"}));
  app.add_option("--method", job.method, "external:<name> or <name> (see `wsnerf adapter list`)");
  app.add_option("--scene", job.scene_dir, "Scene folder (any layout `wsnerf train` reads)");
  app.add_option("--out", job.out_dir, "Run directory (export/, external/, renders/, results.json)");
  app.add_option("--repo", job.repo, "Checkout of the official repository");
  app.add_option("--python", job.python, "Python interpreter of the method's environment");
  app.add_option("--set", job.sets, "variable=value for the spec's command templates (repeatable)");
  app.add_option("--dataset", job.dataset, "Recorded dataset name (default: the scene's parent folder)");
  app.add_option("--seed", job.seed, "Recorded seed (and {seed} of the templates)")->capture_default_str();
  app.add_option("--protocol", job.protocol, "auto | blurrf | nerfbaselines | real")->capture_default_str();
  app.add_option("--models", job.models_dir, "Folder with metric weights (default: $WSNERF_MODELS)");
  app.add_option("--specs", job.specs_dir, "Folder of <method>.json specs (default: $WSNERF_ADAPTERS, "
                                           "else the source tree's baselines_adapters/)");
  app.add_option("--frustum-points", job.frustum_points,
                 "COLMAP layout without a scene model: points sampled in the training frustums")
      ->capture_default_str();
  app.add_flag("--supersede", job.supersede,
               "Move a run of another config in --out into superseded/<hash>/ instead of failing");
  AddThreadsOption(app, &threads);
  return ParseAndRun(app, argc, argv, [&] {
    ApplyThreads(threads);
    if (action == "list") {
      for (const std::string& name : ListAdapterSpecs(job.specs_dir)) {
        const AdapterSpec spec = FindAdapterSpec(name, job.specs_dir);
        const char* cpu = spec.cpu == AdapterSpec::Cpu::kRuns        ? "cpu"
                          : spec.cpu == AdapterSpec::Cpu::kNeedsCuda ? "no-cpu"
                                                                     : "?";
        std::printf("external:%-16s %-12s %-6s %-15s %s\n", name.c_str(),
                    AdapterLayoutName(spec.layout).c_str(), cpu, spec.title.c_str(),
                    spec.repository.c_str());
        if (!spec.cpu_note.empty())
          std::printf("  %s %s\n", spec.cpu == AdapterSpec::Cpu::kRuns ? "on a CPU:" : "not on a CPU:",
                      spec.cpu_note.c_str());
      }
      return kExitOk;
    }
    WSNERF_USER_CHECK(!job.method.empty() && !job.scene_dir.empty() && !job.out_dir.empty(),
                      "adapter ", action, ": --method, --scene and --out are required");
    job.models_dir = ResolveModelsDir(job.models_dir);
    if (action == "export") {
      const ExportManifest m = AdapterExport(job);
      std::printf("exported %zu views (%s layout, hold=%d) to %s\n", m.views.size(), m.layout.c_str(),
                  m.hold, m.data_dir.c_str());
    } else if (action == "run") {
      const Json run = AdapterRun(job);
      std::printf("ran %zu step(s) in %.1f s at commit %s; log %s\n", run["commands"].size(),
                  run["seconds"].get<double>(), run["repository"]["commit"].get<std::string>().c_str(),
                  run["log"].get<std::string>().c_str());
    } else {
      Json results;
      if (action == "import") {
        results = AdapterImport(job);
      } else {
        const AdapterOutcome outcome = AdapterAll(job);
        if (outcome.skipped) std::printf("already done (same config): %s\n", outcome.results_path.c_str());
        results = outcome.results;
      }
      std::printf("%s on %s/%s, protocol %s:", results["method"].get<std::string>().c_str(),
                  results["dataset"].get<std::string>().c_str(),
                  results["scene"].get<std::string>().c_str(),
                  results["protocol"].get<std::string>().c_str());
      for (auto it = results["mean"].begin(); it != results["mean"].end(); ++it)
        std::printf(" %s %s", it.key().c_str(),
                    it.value().is_number() ? std::to_string(it.value().get<double>()).c_str() : "absent");
      std::printf("\n");
    }
    return kExitOk;
  });
}

}  // namespace wsnerf
