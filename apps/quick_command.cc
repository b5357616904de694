// `wsnerf quick`: the README's main job. Generates the quick preset's data, runs the embedded
// quick matrix and renders the tables; a stage whose library is not built is named, not faked.
// Everything is resumable: data whose generator.json matches is kept, done jobs are skipped.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/error.h"
#include "core/json_config.h"
#include "core/progress.h"

#ifdef WSNERF_HAVE_DATASETS
#include "datasets/generator.h"
#endif
#ifdef WSNERF_HAVE_REPORTS
#include "reports/html_report.h"
#include "reports/runner.h"
#include "reports/tables.h"
#endif
#ifdef WSNERF_HAVE_NAFNET
#include "ws_nerf/deblur_training.h"
#endif

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// The embedded default matrix of the main job: every method on the motion split (Table I and,
// with the ablations, Table II) and plain NeRF with no-reference metrics on the real-like split
// (sharp-oracle needs sharp GT, which real-like does not have), trained on poses that COLMAP
// estimates from its blurry views, as the paper's real captures were ("poses": "colmap": run
// once per scene content, cached under runs/<matrix>/colmap/; a scene whose views do not
// register fails its job in the tables and the rest of the matrix runs). Defocus and SB are left out of
// the default only to keep the CPU job short; `--matrix` runs any other selection
// (configs/matrices/). The methods that need the 2D executors get them from the train-deblur
// stage (method_options.executors is added per method). Table II's ablation rows cost one
// ws-nerf run each (~10 min here): `--matrix configs/matrices/quick_table2.json` adds them.
constexpr const char* kQuickMatrix = R"({
  "name": "quick",
  "preset": "quick",
  "datasets": [
    {"name": "motion",  "root": "data/motion/test"},
    {"name": "real",    "root": "data/real/test", "methods": ["nerf"], "poses": "colmap"}
  ],
  "methods": ["nerf", "bad-nerf", "deblur-nerf", "sharp-oracle", "deepdeblurrf", "ws-nerf"],
  "seeds": [0]
})";

// Methods that train towards the 2D executors' estimates.
bool NeedsExecutors(const std::string& method) {
  return method == "deepdeblurrf" || method.rfind("ws-nerf", 0) == 0;
}

void Stage(const char* name, const char* what) { std::printf("\n== %s: %s\n", name, what); }

}  // namespace

int RunQuickCommand(int argc, char** argv) {
  CLI::App app("The main job: generate the quick preset, train every native method on it, "
               "evaluate, and render Table I/II",
               argv[0]);
  std::string out = "runs/quick";
  std::string matrix_path, models;
  std::string preset = "quick";
  uint64_t seed = 0;
  int jobs = 1;
  app.add_option("--preset", preset, "Data and training preset: quick (default) or tiny (CI)")
      ->check(CLI::IsMember({"tiny", "quick"}))->capture_default_str();
  app.add_option("--out", out, "Output folder (data/, runs/, tables/)")->capture_default_str();
  app.add_option("--matrix", matrix_path,
                 "Matrix JSON to run instead of the embedded default (roots relative to --out)");
  app.add_option("--seed", seed, "Seed of the generated data")->capture_default_str();
  app.add_option("--jobs", jobs, "Training jobs at once")->capture_default_str();
  app.add_option("--models", models, "Folder with weight files (LPIPS, ARNIQA, ...)");
  return ParseAndRun(app, argc, argv, [&]() -> int {
    Progress timer("quick", 0);
    const fs::path root = fs::absolute(out);
    std::printf("wsnerf quick: output in %s\n", root.c_str());

    Stage("generate", "BlurRF-like scenes of the quick preset (motion, defocus, sb, real)");
#ifdef WSNERF_HAVE_DATASETS
    const fs::path data = root / "data";
    const fs::path stamp = data / "generator.json";
    bool have_data = false;
    if (fs::exists(stamp)) {
      const Json j = ReadJsonFile(stamp.string());
      have_data = j.value("seed", uint64_t{0}) == seed && j.contains("preset") &&
                  j["preset"].value("name", "") == preset;
    }
    if (have_data) {
      std::printf("data already generated (%s matches preset %s, seed %llu): kept\n",
                  stamp.c_str(), preset.c_str(), static_cast<unsigned long long>(seed));
    } else {
      GeneratorOptions options;
      options.preset = preset;
      options.seed = seed;
      options.out_dir = data.string();
      const GeneratorResult result = Generate(options);
      std::printf("generated %zu scenes in %s; preview: %s\n", result.scenes.size(),
                  FormatDuration(result.seconds).c_str(), result.preview_path.c_str());
    }
#else
    std::printf("NOT AVAILABLE: the datasets library is not built; nothing else can run.\n");
    return kExitOk;
#endif

#ifdef WSNERF_HAVE_REPORTS
    Json embedded = Json::parse(kQuickMatrix);
    embedded["name"] = preset;
    embedded["preset"] = preset;
    MatrixSpec spec = matrix_path.empty()
                          ? ParseMatrix(embedded, "embedded quick matrix", root.string())
                          : ReadMatrixFile(matrix_path, root.string());
    Stage("train-deblur", "2D executors (NAFNet N0 and Ng) on the training scenes");
    std::string executors;
    bool needs_executors = false;
    for (const std::string& method : spec.methods) needs_executors |= NeedsExecutors(method);
    for (const MatrixDataset& d : spec.datasets) {
      for (const std::string& method : d.methods) needs_executors |= NeedsExecutors(method);
    }
#ifdef WSNERF_HAVE_NAFNET
    if (!needs_executors) {
      std::printf("no method of the matrix needs them: skipped\n");
    } else {
      TrainDeblurRequest request;
      request.data_dir = data.string();
      request.out_dir = (root / "executors" / preset).string();
      request.preset = preset;
      const TrainDeblurOutcome outcome = TrainDeblur(request);
      executors = request.out_dir;
      std::printf("%s %s\n", outcome.skipped ? "executors already trained (kept):" : "executors:",
                  outcome.results_path.c_str());
    }
#else
    std::printf("NOT AVAILABLE: the NAFNet library is not built; methods that need the "
                "executors (deepdeblurrf, ws-nerf and its ablations) are dropped.\n");
#endif

    if (executors.empty()) {
      auto drop = [](std::vector<std::string>* methods) {
        methods->erase(std::remove_if(methods->begin(), methods->end(), NeedsExecutors),
                       methods->end());
      };
      drop(&spec.methods);
      // A dataset whose own list empties would fall back to all methods: drop it instead.
      std::vector<MatrixDataset> kept;
      for (MatrixDataset& d : spec.datasets) {
        const bool had_list = !d.methods.empty();
        drop(&d.methods);
        if (!had_list || !d.methods.empty()) kept.push_back(d);
      }
      spec.datasets = kept;
    }
    for (const std::string& method : spec.methods) {
      if (NeedsExecutors(method) && !executors.empty()) {
        spec.method_overrides[method].push_back("method_options.executors=" + executors);
      }
    }
    Stage("bench", "the quick matrix (methods x scenes x seeds)");
    RunnerOptions runner;
    runner.runs_root = (root / "runs").string();
    runner.jobs = jobs;
    runner.models_dir = models;
    const std::vector<JobStatus> statuses = RunMatrix(spec, runner);
    int failed = 0;
    for (const JobStatus& s : statuses) failed += s.state == "failed";

    Stage("tables", "Table I and Table II");
    const std::string runs_dir = (root / "runs" / spec.name).string();
    std::string paper;
#ifdef WSNERF_SOURCE_DIR
    paper = std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json";
#endif
    const std::string md = WriteTables(CollectResults(runs_dir), (root / "tables").string(),
                                       ReadPaperTables(paper), CollectFailures(runs_dir));
    std::printf("%s\ntables written to %s/ (md, tex, csv, per_scene.md)\n", md.c_str(),
                (root / "tables").c_str());
    const HtmlReportResult report =
        WriteHtmlReport(runs_dir, (root / "tables").string(), ReadPaperTables(paper), {});
    std::printf("report: %s (open it in a browser; self-contained)\n", report.path.c_str());
    std::printf("quick finished in %s\n", FormatDuration(timer.ElapsedSeconds()).c_str());
    if (failed > 0) {
      std::fprintf(stderr, "%d job(s) failed; their logs are named above\n", failed);
      return kExitInternalError;
    }
#else
    std::printf("NOT AVAILABLE: the reports library is not built.\n");
#endif
    return kExitOk;
  });
}

}  // namespace wsnerf
