#include "reports/quick_job.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/external_method.h"
#include "core/json_config.h"
#include "core/progress.h"
#include "datasets/generator.h"
#include "methods/method_registry.h"
#include "networks/deblur_training.h"
#include "reports/html_report.h"
#include "reports/real_split_niqe.h"
#include "reports/runner.h"
#include "reports/tables.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// The embedded default matrix of the main job: every method on the motion split (Table I) and
// plain NeRF with no-reference metrics on the real-like split (sharp-oracle needs sharp GT,
// which real-like does not have), trained on poses that COLMAP estimates from its blurry views,
// as the paper's real captures were ("poses": "colmap": run once per scene content, cached
// under runs/<matrix>/colmap/; a scene whose views do not register fails its job in the tables
// and the rest of the matrix runs). Defocus and SB are left out of the default only to keep the
// CPU job short; `--matrix` runs any other selection (configs/matrices/). The methods that need
// the 2D executors get them from the train-deblur stage. Table II (ws-nerf's three ablations)
// is on the motion scene at seed 0; `--matrix configs/matrices/quick_table2.json` adds seeds 1
// and 2 of Table II, `configs/matrices/full.json` everything else.
constexpr const char* kQuickMatrix = R"({
  "name": "quick",
  "preset": "quick",
  "datasets": [
    {"name": "motion",  "root": "data/motion/test"},
    {"name": "real",    "root": "data/real/test", "methods": ["nerf"], "poses": "colmap"}
  ],
  "methods": ["nerf", "bad-nerf", "deblur-nerf", "sharp-oracle", "deepdeblurrf", "ws-nerf",
              "ws-nerf/no-world-state", "ws-nerf/no-mamba", "ws-nerf/no-fusion"],
  "seeds": [0]
})";

// The quick preset trains 2048 pixels per step at 48 samples per ray; the main job halves the
// pixels and marches 32 samples, so that its 10 jobs fit the README's bar (20 minutes and 4 GB
// on 2 cores after the build). On the quick motion test scene, seed 0, two 1-thread jobs at a
// time: ws-nerf 770 s -> 208 s (hooks 98 s), 20.37 -> 19.61 dB; bad-nerf 465 -> 109 s, 20.29 ->
// 19.48; nerf 75 -> 25 s, 19.48 -> 19.15 (4 patches at 48 samples: ws-nerf 309 s, 19.71 dB;
// binary of 3391619, 4 patches of 16 px). The job's 1024 pixels are one 16-px patch (the guide
// losses' SSIM needs it) and 768 scatter pixels, as the preset's 2048 are two and 1536: at equal
// time per step that gave sharp-oracle +2.7 / +1.7 dB over 4 patches of 16 px, bad-nerf +1.6 /
// +1.6, ws-nerf +1.2 / +1.6 (quick motion scenes of tuning seeds 100 / 101,
// docs/convergence_study.md). configs/matrices/quick_table2.json and full.json carry the same
// overrides (a test checks), so their runs extend this job's.
const std::vector<std::string> kQuickBudgetOverrides = {
    "sampler.num_patches=1", "sampler.scatter_patches=768", "render.max_samples_per_ray=32"};

// ws-nerf's reward scores the centred half of each side of its 4 reward views (3 x 2 NIQE
// blocks of 32 px instead of 6 x 4): the reward renders were 13.2 of the 23.9 s of hooks in
// the main job's ws-nerf run. On the tuning seeds 100 / 101 (quick motion scene, the job's
// configuration): test PSNR 22.594 -> 22.626 and 20.341 -> 20.326 dB; the damping, which
// triggers when the reward's EMA falls under 1 NIQE point per control step, started 2 control
// steps earlier on seed 100 (its first EMA 1.10 vs 0.98) and 2 later on seed 101. Reported on
// seed 0 (this job, 549ac0f): ws-nerf 20.313 -> 20.334, its ablations +0.01..+0.07 dB, hooks
// 24% -> 14.7% of its training time; on seed 1: the same run bit for bit (19.9026 dB).
const std::vector<std::string> kQuickWsNerfOverrides = {"method_options.reward_crop=0.5"};

void Stage(const char* name, const char* what) { std::printf("\n== %s: %s\n", name, what); }

void GenerateData(const QuickJobOptions& options, const fs::path& data, int test_scenes) {
  Stage("generate", "BlurRF-like scenes of the quick preset (motion, defocus, sb, real)");
  if (GeneratedDataMatches(data.string(), options.preset, options.data_seed, test_scenes)) {
    std::printf("data already generated (%s/generator.json matches preset %s, seed %llu): kept\n",
                data.c_str(), options.preset.c_str(),
                static_cast<unsigned long long>(options.data_seed));
    return;
  }
  GeneratorOptions generator;
  generator.preset = options.preset;
  generator.seed = options.data_seed;
  if (test_scenes > 0) generator.test_scenes = test_scenes;
  generator.out_dir = data.string();
  const GeneratorResult result = Generate(generator);
  std::printf("generated %zu scenes in %s; preview: %s\n", result.scenes.size(),
              FormatDuration(result.seconds).c_str(), result.preview_path.c_str());
}

RealSplitNiqe PrepareNiqe(const fs::path& data) {
  Stage("niqe", "the real-like split's NIQE model, checked on the split's own views");
  RealSplitNiqe niqe = PrepareRealSplitNiqe(data.string());
  if (niqe.model_path.empty()) {
    std::printf("no real-like split in %s: skipped\n", data.c_str());
    return niqe;
  }
  auto line = [](const char* what, const Json& o) {
    if (o.is_null()) return;
    std::printf("%s: sharp GT below blurry input on %d/%d views (min margin %+.3f)\n", what,
                o.value("sharp_below_blurry", 0), o.value("views", 0), o.value("min_margin", 0.0));
  };
  line("in-domain model, 32-px blocks (scores the table)", niqe.ordering);
  line("official model, 96-px blocks (not used)", niqe.official_ordering);
  if (!niqe.ordering.value("all_ordered", false))
    std::printf("WARNING: the in-domain NIQE model does not order every real-like view; the "
                "tables state the count\n");
  return niqe;
}

// Returns the executors' folder, or "" when none were trained (not needed or not built).
std::string TrainExecutors(const QuickJobOptions& options, const fs::path& root,
                           const MatrixSpec& spec) {
  Stage("train-deblur", "2D executors (NAFNet N0 and Ng) on the training scenes");
  if (!MatrixNeedsExecutors(spec)) {
    std::printf("no method of the matrix needs them: skipped\n");
    return "";
  }
  TrainDeblurRequest request;
  request.data_dir = (root / "data").string();
  request.out_dir = (root / "executors" / options.preset).string();
  request.preset = options.preset;
  const TrainDeblurOutcome outcome = TrainDeblur(request);
  std::printf("%s %s\n", outcome.skipped ? "executors already trained (kept):" : "executors:",
              outcome.results_path.c_str());
  return request.out_dir;
}

}  // namespace

void QuickJobOptions::Check() const {
  WSNERF_USER_CHECK(!out_dir.empty(), "quick: --out must not be empty");
  WSNERF_USER_CHECK(preset == "quick" || preset == "tiny", "quick: --preset must be quick or tiny (got '",
                    preset, "')");
  WSNERF_USER_CHECK(jobs >= 1, "quick: --jobs must be >= 1 (got ", jobs, ")");
}

const std::vector<std::string>& QuickBudgetOverrides() { return kQuickBudgetOverrides; }
const std::vector<std::string>& QuickWsNerfOverrides() { return kQuickWsNerfOverrides; }

MatrixSpec QuickMatrix(const std::string& preset, const std::string& out_dir) {
  Json embedded = Json::parse(kQuickMatrix);
  embedded["name"] = preset;
  embedded["preset"] = preset;
  if (preset == "quick") {
    embedded["overrides"] = kQuickBudgetOverrides;
    for (const Json& method : embedded["methods"]) {
      const std::string name = method.get<std::string>();
      if (name.rfind("ws-nerf", 0) == 0) embedded["method_overrides"][name] = kQuickWsNerfOverrides;
    }
  }
  return ParseMatrix(embedded, "embedded quick matrix", out_dir);
}

bool NeedsExecutors(const std::string& method) {
  return method == "deepdeblurrf" || method.rfind("ws-nerf", 0) == 0;
}

bool MatrixNeedsExecutors(const MatrixSpec& spec) {
  bool needs = std::any_of(spec.methods.begin(), spec.methods.end(), NeedsExecutors);
  for (const MatrixDataset& d : spec.datasets) {
    needs |= std::any_of(d.methods.begin(), d.methods.end(), NeedsExecutors);
  }
  return needs;
}

void CheckMatrixMethodsRun(const MatrixSpec& spec) {
  std::vector<std::string> methods = spec.methods;
  for (const MatrixDataset& d : spec.datasets) methods.insert(methods.end(), d.methods.begin(), d.methods.end());
  for (const std::string& method : methods) {
    if (IsExternalMethod(method)) continue;  // resolved through its adapter spec by the runner
    try {
      FindMethod(method);
    } catch (const UserError& e) {
      throw UserError("quick: method '" + method + "' of the matrix cannot run in this build (" +
                      e.what() + ")");
    }
  }
}

void UseExecutors(const std::string& executors_dir, MatrixSpec* spec) {
  std::set<std::string> methods(spec->methods.begin(), spec->methods.end());
  for (const MatrixDataset& d : spec->datasets) methods.insert(d.methods.begin(), d.methods.end());
  for (const std::string& method : methods) {
    if (NeedsExecutors(method)) {
      spec->method_overrides[method].push_back("method_options.executors=" + executors_dir);
    }
  }
}

bool GeneratedDataMatches(const std::string& data_dir, const std::string& preset,
                          uint64_t data_seed, int test_scenes) {
  const fs::path stamp = fs::path(data_dir) / "generator.json";
  if (!fs::exists(stamp)) return false;
  const Json j = ReadJsonFile(stamp.string());
  // real_scale arrived with the real-like split's sharp views (DATA/real/sharp): older data
  // lacks both and is generated again.
  return j.value("seed", uint64_t{0}) == data_seed && j.contains("preset") &&
         j["preset"].is_object() && j["preset"].value("name", "") == preset &&
         j["preset"].value("real_scale", 0) == GetGeneratorPreset(preset).real_scale &&
         j["preset"].value("test_scenes", -1) ==
             (test_scenes > 0 ? test_scenes : GetGeneratorPreset(preset).test_scenes);
}

QuickJobResult RunQuickJob(const QuickJobOptions& options) {
  options.Check();
  Progress timer("quick", 0);
  const fs::path root = fs::absolute(options.out_dir);
  std::printf("wsnerf quick: output in %s\n", root.c_str());
  MatrixSpec spec = options.matrix_path.empty()
                        ? QuickMatrix(options.preset, root.string())
                        : ReadMatrixFile(options.matrix_path, root.string());
  GenerateData(options, root / "data", spec.test_scenes);

  // Every method of the matrix runs or the job stops: a method that cannot run in this build is
  // an error naming it (FindMethod), never a silently shorter table.
  CheckMatrixMethodsRun(spec);
  UseRealSplitNiqe(PrepareNiqe(root / "data"), &spec);
  const std::string executors = TrainExecutors(options, root, spec);
  if (!executors.empty()) UseExecutors(executors, &spec);

  Stage("bench", "the quick matrix (methods x scenes x seeds)");
  std::string overrides;
  for (const std::string& o : spec.overrides) overrides += " --set " + o;
  std::printf("training preset %s%s%s\n", spec.preset.c_str(),
              overrides.empty() ? "" : ", for every job:", overrides.c_str());
  RunnerOptions runner;
  runner.runs_root = (root / "runs").string();
  runner.jobs = options.jobs;
  runner.models_dir = options.models_dir;
  const std::vector<JobStatus> statuses = RunMatrix(spec, runner);
  QuickJobResult result;
  result.jobs_total = static_cast<int>(statuses.size());
  for (const JobStatus& s : statuses) result.jobs_failed += s.state == JobState::kFailed;

  Stage("tables", "Table I and Table II");
  const std::string runs_dir = (root / "runs" / spec.name).string();
  result.tables_dir = (root / "tables").string();
  const std::optional<Json> paper = ReadPaperTables(options.paper_tables);
  result.tables_markdown =
      WriteTables(CollectResults(runs_dir), result.tables_dir, paper, CollectFailures(runs_dir));
  std::printf("%s\ntables written to %s/ (md, tex, csv, per_scene.md)\n",
              result.tables_markdown.c_str(), result.tables_dir.c_str());
  result.report_path = WriteHtmlReport(runs_dir, result.tables_dir, paper, {}).path;
  std::printf("report: %s (open it in a browser; self-contained)\n", result.report_path.c_str());
  result.seconds = timer.ElapsedSeconds();
  std::printf("quick finished in %s\n", FormatDuration(result.seconds).c_str());
  return result;
}

}  // namespace wsnerf
