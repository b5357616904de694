#include "methods/run_method.h"

#include <sys/resource.h>

#include <chrono>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/logging.h"
#include "core/sha256.h"
#include "core/weights.h"
#include "datasets/colmap_scene.h"
#include "datasets/scene_io.h"
#include "engine/field/mixed_precision.h"
#include "engine/trainer/train_presets.h"
#include "engine/trainer/trainer.h"
#include "methods/method_registry.h"
#include "metrics/evaluate_renders.h"
#include "metrics/protocol.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// Deep merge of `patch` into `base` (objects recursively, everything else replaced).
void MergeInto(Json* base, const Json& patch) {
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    if (it.value().is_object() && base->contains(it.key()) && (*base)[it.key()].is_object()) {
      MergeInto(&(*base)[it.key()], it.value());
    } else {
      (*base)[it.key()] = it.value();
    }
  }
}

bool AllTestViewsHaveGt(const Scene& scene) {
  const std::vector<int> test = scene.TestIndices();
  if (test.empty()) return false;
  for (int v : test) {
    if (!fs::exists(scene.ResolvePath(scene.views[v].image_path))) return false;
  }
  return true;
}

TrainerOptions OptionsFromConfig(const Json& config, const std::string& context) {
  return ReadCheckedTrainerOptions(config.at("trainer"), context);
}

// Renders every test view at its given pose into <dir>/renders/test/<view>.png.
std::vector<RenderedView> RenderTestViews(Trainer& trainer, const Scene& scene,
                                          const std::string& dir) {
  const fs::path render_dir = fs::path(dir) / "renders" / "test";
  CreateDirectories(render_dir.string());
  std::vector<RenderedView> rendered;
  for (int v : scene.TestIndices()) {
    const View& view = scene.views[v];
    const std::string out = (render_dir / (view.name + ".png")).string();
    WriteImage(out, trainer.RenderViewSrgb(v));
    rendered.push_back({view.name, out, scene.ResolvePath(view.image_path)});
  }
  return rendered;
}

}  // namespace

void RunRequest::Check() const {
  WSNERF_USER_CHECK(!method.empty(), "train: --method is required");
  WSNERF_USER_CHECK(!scene_dir.empty(), "train: --scene is required");
  WSNERF_USER_CHECK(!out_dir.empty(), "train: --out is required");
  WSNERF_USER_CHECK(fs::is_directory(scene_dir), scene_dir, ": scene folder not found");
  FindMethod(method);
  TrainPreset(preset);
  WSNERF_USER_CHECK(protocol == "auto" || protocol == "blurrf" || protocol == "nerfbaselines" ||
                        protocol == "real",
                    "train: --protocol must be auto, blurrf, nerfbaselines or real");
}

// evaluation.niqe_model (a niqe-fit JSON or the official .mat; "" = the default model) and
// evaluation.niqe_block_size: checked here, and the model's sha256 joins the config so that a
// refitted model re-evaluates the run.
static void CheckEvaluationConfig(Json* evaluation) {
  for (const auto& [key, value] : evaluation->items()) {
    WSNERF_USER_CHECK(key == "niqe_model" || key == "niqe_block_size", "--set evaluation.", key,
                      ": unknown key (known: niqe_model, niqe_block_size)");
  }
  WSNERF_USER_CHECK((*evaluation)["niqe_model"].is_string(),
                    "--set evaluation.niqe_model: expected a path");
  WSNERF_USER_CHECK((*evaluation)["niqe_block_size"].is_number_integer(),
                    "--set evaluation.niqe_block_size: expected an integer");
  const int block = (*evaluation)["niqe_block_size"].get<int>();
  WSNERF_USER_CHECK(block >= 8 && block % 2 == 0, "--set evaluation.niqe_block_size=", block,
                    ": must be even and at least 8");
  const std::string model = (*evaluation)["niqe_model"].get<std::string>();
  if (!model.empty()) {
    WSNERF_USER_CHECK(fs::is_regular_file(model), "--set evaluation.niqe_model=", model,
                      ": no such file");
    (*evaluation)["niqe_model"] = fs::absolute(model).lexically_normal().string();
    (*evaluation)["niqe_model_sha256"] = Sha256File(model);
  }
}

Json ResolveRunConfig(const RunRequest& request) {
  request.Check();
  const MethodInfo& method = FindMethod(request.method);
  const TrainerOptions defaults;
  Json trainer = TrainerOptionsToJson(defaults);
  MergeInto(&trainer, TrainPreset(request.preset));
  Json method_options = Json::object();
  method.configure(&trainer, &method_options);
  const fs::path scene_path = fs::absolute(request.scene_dir).lexically_normal();
  std::string scene_name = scene_path.filename().string();
  if (scene_name.empty()) scene_name = scene_path.parent_path().filename().string();
  std::string dataset = request.dataset;
  if (dataset.empty()) dataset = scene_path.parent_path().filename().string();
  Json config = {{"method", request.method},
                 {"scene_dir", scene_path.string()},
                 {"scene", scene_name},
                 {"dataset", dataset},
                 {"seed", request.seed},
                 {"preset", request.preset},
                 {"protocol", request.protocol},
                 {"trainer", trainer},
                 {"method_options", method_options}};
  // A scene whose poses COLMAP estimated (datasets/colmap_scene.h): which estimate, so that a
  // folder made again (new poses, same path) trains again. Given poses add nothing.
  const Json poses = ReadPosesRecord(scene_path.string());
  if (poses.value("source", std::string()) == "colmap") {
    config["poses"] = {{"source", "colmap"},
                       {"cache", poses.value("cache", std::string())},
                       {"record_sha256", Sha256File((scene_path / kPosesRecordFile).string())}};
  }
  // Evaluation settings exist in a config only when a run sets one (e.g. the real-like split's
  // NIQE model, reports/quick_job.cc), so every other run keeps its config hash.
  for (const std::string& assignment : request.overrides) {
    if (assignment.rfind("evaluation.", 0) == 0) {
      config["evaluation"] = {{"niqe_model", ""}, {"niqe_block_size", NiqeOptions().block_size}};
    }
  }
  for (const std::string& assignment : request.overrides) {
    const std::string key = assignment.substr(0, assignment.find('='));
    const std::string top = key.substr(0, key.find('.'));
    WSNERF_USER_CHECK(assignment.find('=') != std::string::npos, "--set '", assignment,
                      "': expected key=value");
    WSNERF_USER_CHECK(top != "method" && top != "scene_dir" && top != "seed" && top != "preset",
                      "--set '", assignment, "': use the --", top == "scene_dir" ? "scene" : top,
                      " option for that");
    if (config.contains(top) && top != "scene" && top != "dataset") {
      ApplyOverride(&config, assignment, /*allow_new=*/top == "method_options");
    } else {
      Json trainer_only = config["trainer"];
      ApplyOverride(&trainer_only, assignment);
      config["trainer"] = trainer_only;
    }
  }
  if (config.contains("evaluation")) CheckEvaluationConfig(&config["evaluation"]);
  if (method.resolve_options) {
    config["method_options"] = method.resolve_options(config["method_options"]);
  }
  const TrainerOptions resolved = OptionsFromConfig(config, "--set");  // types, keys, ranges
  // "auto" precision becomes bf16 or fp32 by CPU: the resolved one is part of the config (and of
  // its hash), so a folder trained in bf16 is not "done" for a machine that would run fp32.
  config["precision_resolved"] =
      PrecisionName(ResolvePrecision(resolved.field.precision, resolved.device));
  return config;
}

int64_t PeakMemoryBytes() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<int64_t>(usage.ru_maxrss) * 1024;
}

// What trained: steps, losses, the blur model and every setting a reader needs to compare runs.
Json TrainingRecord(const TrainSummary& summary, const TrainerOptions& used) {
  auto finite_or_null = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return {{"iterations", summary.steps},
          {"resumed_from", summary.resumed_from},
          {"first_loss", summary.first_loss},
          {"last_loss", summary.last_loss},
          {"first_probe_psnr", finite_or_null(summary.first_probe_psnr)},
          {"last_probe_psnr", finite_or_null(summary.last_probe_psnr)},
          {"rays_per_iteration", used.sampler.RaysPerBatch() * used.RaysPerPixel()},
          {"virtual_cameras", used.blur_model ? used.trajectory.num_virtual_cameras : 1},
          {"blur_kernel", BlurKernelName(used.blur_kernel)},
          {"kernel_points", used.blur_kernel == BlurKernel::kNone ? 0 : used.kernel.num_points},
          {"precision", PrecisionJson(used.field.precision, used.device)},
          {"learning_rates",
           {{"mlp", {used.lr_mlp_init, used.lr_mlp_final}},
            {"grid", {used.lr_grid_init, used.lr_grid_final}},
            {"pose", {used.lr_pose_init, used.lr_pose_final}},
            {"schedule", "exponential"}}},
          {"near", used.render.near},
          {"far", used.render.far},
          {"contraction",
           {{"type", ContractionTypeName(used.field.contraction.type)},
            {"center", used.field.contraction.center},
            {"half_extent", used.field.contraction.half_extent}}}};
}

namespace {

// A folder that holds another configuration is moved into superseded/ (--supersede) or
// discarded (--overwrite), or the run stops.
RunFolderOptions TrainFolderOptions(const RunRequest& request) {
  RunFolderOptions o;
  o.entries = {"checkpoints", "renders", "telemetry.jsonl", "results.json", "log.txt",
               "config.json"};
  o.offers_overwrite = true;
  o.offers_supersede = true;
  o.overwrite = request.overwrite;
  o.supersede = request.supersede;
  o.log_supersede = true;
  return o;
}

}  // namespace

RunOutcome RunMethod(const RunRequest& request) {
  Json config = ResolveRunConfig(request);
  const std::string hash = ConfigHash(config);
  config["config_hash"] = hash;
  const std::string dir = request.out_dir;
  RunOutcome outcome;
  outcome.results_path = RunResultsPath(dir);
  if (std::optional<Json> done = ReadDoneResults(dir, hash)) {
    outcome.skipped = true;
    outcome.results = std::move(*done);
    return outcome;
  }
  ClaimRunFolder(dir, config, TrainFolderOptions(request));
  const RunLogFile log_file(dir);

  const MethodInfo& method = FindMethod(request.method);
  Scene scene = ReadScene(config.at("scene_dir").get<std::string>());
  method.check_scene(scene);
  TrainerOptions options = OptionsFromConfig(config, RunConfigPath(dir));
  ResolveAutoBounds(scene, &options);  // hooks see the final near/far and contraction
  MethodContext context;
  context.models_dir = ResolveModelsDir(request.models_dir);
  context.seed = request.seed;
  context.method_options = config.at("method_options");
  std::shared_ptr<TrainerHooks> hooks =
      method.make_hooks ? method.make_hooks(scene, options, context) : nullptr;
  LogInfo("train {} on {} ({} training views, {} test views), preset {}, seed {}, config {}",
          request.method, scene.root, scene.TrainIndices().size(), scene.TestIndices().size(),
          request.preset, request.seed, hash.substr(0, 12));

  Trainer trainer(scene, options, request.seed, dir, hooks);
  TrainSummary summary = trainer.Train();

  // Test views: render, save as PNG, evaluate the saved files against the GT files.
  using Clock = std::chrono::steady_clock;
  const auto render_start = Clock::now();
  const std::vector<RenderedView> rendered = RenderTestViews(trainer, scene, dir);
  const double render_seconds = std::chrono::duration<double>(Clock::now() - render_start).count();

  std::string protocol = config.at("protocol").get<std::string>();
  if (protocol == "auto") protocol = AllTestViewsHaveGt(scene) ? "blurrf" : "real";
  MetricResources resources;
  resources.models_dir = context.models_dir;
  if (config.contains("evaluation")) {
    resources.niqe_model_path = config.at("evaluation").at("niqe_model").get<std::string>();
    resources.niqe.block_size = config.at("evaluation").at("niqe_block_size").get<int>();
  }
  const RenderEvaluation evaluation = EvaluateRenders(MetricEvaluator(protocol, resources), rendered);
  const Json& metrics = evaluation.summary;
  Json weights = metrics.value("weights", Json::object());
  weights["controller"] = "none";
  MergeInto(&weights, hooks ? hooks->ResultsRecord() : Json::object());

  const TrainerOptions& used = trainer.options();
  Json environment = EnvironmentJson(used.device);
  environment["threads"] = request.threads > 0 ? request.threads : NumThreads();
  Json results = {
      {"method", request.method},
      {"dataset", config.at("dataset")},
      {"scene", config.at("scene")},
      {"scene_dir", config.at("scene_dir")},
      {"seed", request.seed},
      {"preset", request.preset},
      {"config_hash", hash},
      {"protocol", protocol},
      {"metrics", metrics.value("metrics", Json::array())},
      {"mean", metrics.value("mean", Json::object())},
      {"per_image", metrics.value("per_image", Json::object())},
      {"count", rendered.size()},
      {"weights", weights},
      {"training", TrainingRecord(summary, used)},
      {"timings",
       {{"train_seconds", summary.train_seconds},
        {"hook_seconds", summary.hook_seconds},
        {"train_seconds_without_hooks", summary.train_seconds - summary.hook_seconds},
        {"rays_per_second", summary.rays_per_second},
        {"rays_per_second_without_hooks", summary.rays_per_second_without_hooks},
        {"render_seconds", render_seconds},
        {"eval_seconds", evaluation.seconds},
        {"peak_memory_bytes", PeakMemoryBytes()}}},
      {"environment", environment},
      // Where the cameras came from: {"source": "given"}, or the estimated-pose folder's record
      // (datasets/colmap_scene.h: "colmap", views registered, ATE, cache key).
      {"poses", ReadPosesRecord(config.at("scene_dir").get<std::string>())},
      {"sha256", {{"renders", evaluation.render_sha256}, {"gt", evaluation.gt_sha256}}},
      {"renders_dir", "renders/test"}};
  // How the no-reference metrics scored (the tables state it beside a NIQE column).
  results["evaluation"] = {{"niqe_model", resources.niqe_model_path.empty()
                                              ? std::string("default")
                                              : resources.niqe_model_path},
                           {"niqe_block_size", resources.niqe.block_size}};
  if (fs::path(resources.niqe_model_path).extension() == ".json") {
    results["evaluation"]["niqe_model_info"] =
        ReadJsonFile(resources.niqe_model_path).value("info", Json::object());
  }
  WriteJsonFile(outcome.results_path, results);  // last, atomically
  outcome.results = results;
  return outcome;
}

std::vector<std::string> RenderRun(const std::string& run_dir, const std::string& split,
                                   const std::string& out_dir_option) {
  WSNERF_USER_CHECK(split == "test" || split == "train", "render: --split must be test or train");
  const std::string config_path = RunConfigPath(run_dir);
  WSNERF_FILE_CHECK(fs::exists(config_path), config_path, "not a run directory (no config.json)");
  Json config = ReadJsonFile(config_path);
  WSNERF_FILE_CHECK(config.contains("trainer") && config.contains("scene_dir") &&
                        config.contains("seed"),
                    config_path, "lacks trainer/scene_dir/seed");
  const std::string checkpoint = CheckpointPath(run_dir);
  WSNERF_FILE_CHECK(fs::exists(checkpoint), checkpoint, "no checkpoint: the run has not trained");
  TrainerOptions options = OptionsFromConfig(config, config_path);
  Scene scene = ReadScene(config.at("scene_dir").get<std::string>());
  Trainer trainer(scene, options, config.at("seed").get<uint64_t>(), "");
  trainer.Restore(checkpoint);
  const std::string out_dir =
      out_dir_option.empty() ? (fs::path(run_dir) / "renders" / split).string() : out_dir_option;
  CreateDirectories(out_dir);
  std::vector<std::string> written;
  for (int v : split == "test" ? scene.TestIndices() : scene.TrainIndices()) {
    const std::string path = (fs::path(out_dir) / (scene.views[v].name + ".png")).string();
    WriteImage(path, trainer.RenderViewSrgb(v));
    written.push_back(path);
  }
  return written;
}

}  // namespace wsnerf
