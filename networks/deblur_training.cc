#include "networks/deblur_training.h"

#include <sys/resource.h>

#include <filesystem>
#include <optional>
#include <utility>

#include "core/environment.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/run_folder.h"
#include "core/sha256.h"
#include "engine/trainer/train_options.h"
#include "networks/deblur_bootstrap.h"
#include "networks/deblur_common.h"
#include "networks/deblur_data.h"
#include "networks/deblur_stage_trainer.h"
#include "networks/deblur_validation.h"
#include "networks/reward_model.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

using deblur::BootstrapRenders;
using deblur::BootstrapTrainerOptions;
using deblur::CheckCropsFit;
using deblur::Clock;
using deblur::DeblurData;
using deblur::kCommandName;
using deblur::LoadDeblurData;
using deblur::Seconds;
using deblur::StageJson;
using deblur::StageSummary;
using deblur::StageTrainer;
using deblur::Validate;
using deblur::WeightsPath;

int64_t PeakMemory() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<int64_t>(usage.ru_maxrss) * 1024;
}

int64_t ParameterCount(const NafNetImpl& net) {
  int64_t n = 0;
  for (const at::Tensor& p : net.parameters()) n += p.numel();
  return n;
}

// train-deblur has --overwrite only. The reward model file is no entry: a session rewrites it
// before results.json.
RunFolderOptions DeblurFolderOptions(const TrainDeblurRequest& request) {
  RunFolderOptions o;
  o.kind = "train-deblur run";
  o.entries = {"checkpoints", "bootstrap",   "telemetry.jsonl", "results.json",
               "log.txt",     "config.json", "n0.safetensors",  "ng.safetensors"};
  o.offers_overwrite = true;
  o.overwrite = request.overwrite;
  return o;
}

// One session in a claimed run folder: what it read, trained and measured, in the order
// results.json reports it.
struct Session {
  std::string dir, hash, preset;
  uint64_t seed = 0;
  DeblurTrainingOptions options;
  std::vector<std::string> scenes;
  DeblurData data;
  Clock::time_point start;
  double load_seconds = 0;
  NafNet n0{nullptr}, ng{nullptr};
  StageSummary n0_summary, ng_summary;
  Json bootstrap = nullptr;
  double bootstrap_seconds = 0;
  Json validation;
  double validation_seconds = 0;
  Json reward;
};

// Reads the options back from the written config (what a resume sees) and the data.
Session StartSession(const Json& config, const std::string& dir, const std::string& preset) {
  Session s;
  s.dir = dir;
  s.hash = config.at("config_hash").get<std::string>();
  s.preset = preset;
  ReadDeblurTrainingOptions(config.at("options"), RunConfigPath(dir), &s.options);
  s.options.Check();
  s.seed = config.at("seed").get<uint64_t>();
  s.start = Clock::now();
  const auto load_start = Clock::now();
  s.scenes = config.at("scenes").get<std::vector<std::string>>();
  s.data = LoadDeblurData(config.at("data_dir"), s.scenes, s.options.validation_every,
                          s.options.render_input == RenderInput::kBootstrap);
  CheckCropsFit(s.data, s.options.crop_size);
  s.load_seconds = Seconds(load_start);
  LogInfo(
      "train-deblur: {} scenes, {} training / {} validation views, preset {}, render input {}, "
      "config {}",
      s.scenes.size(), s.data.train.size(), s.data.validation.size(), preset,
      RenderInputName(s.options.render_input), s.hash.substr(0, 12));
  return s;
}

// Initial weights from the seed (on a resume the checkpoint overwrites them).
void MakeNetworks(Session* s) {
  const at::Device device(s->options.device);
  at::manual_seed(s->seed);
  s->n0 = NafNet(s->options.n0);
  at::manual_seed(s->seed + 1);
  s->ng = NafNet(s->options.ng);
  s->n0->to(device);
  s->ng->to(device);
}

// N0, the bootstrap renders (render_input "bootstrap") and Ng, each network's weights saved when
// its stage ends. False when stop_after_steps ended the session first.
bool TrainNetworks(Session* s, int64_t stop_after_steps) {
  const DeblurTrainingOptions& o = s->options;
  int64_t budget = stop_after_steps;
  s->n0_summary =
      StageTrainer("n0", 0, *s->n0, o.n0_steps, 0, s->data, o, s->seed, s->dir, &budget).Run();
  if (!s->n0_summary.finished) return false;
  SaveNafNetWeights(*s->n0, WeightsPath(s->dir, "n0"));

  if (o.render_input == RenderInput::kBootstrap) {
    s->bootstrap = BootstrapRenders(&s->data, *s->n0, o, s->seed, s->dir, &s->bootstrap_seconds);
  }
  s->ng_summary =
      StageTrainer("ng", 1, *s->ng, o.ng_steps, o.n0_steps, s->data, o, s->seed, s->dir, &budget)
          .Run();
  if (!s->ng_summary.finished) return false;
  SaveNafNetWeights(*s->ng, WeightsPath(s->dir, "ng"));
  return true;
}

void ValidateNetworks(Session* s) {
  s->validation = Validate(s->data, *s->n0, *s->ng, s->options, s->seed, &s->validation_seconds);
  const Json& mean = s->validation.at("mean");
  LogInfo(
      "train-deblur validation PSNR ({} views): blurry {:.2f}  N0 {:.2f}  Ng(proxy) {:.2f}  "
      "Ng(blurry as render) {:.2f} dB",
      mean.at("views").get<int>(), mean.at("blurry").get<double>(), mean.at("n0").get<double>(),
      mean.at("ng_proxy").get<double>(), mean.at("ng_blurry").get<double>());
}

// The WS-NeRF reward's pristine NIQE model, fitted on the same training scenes' sharp GT.
void FitReward(Session* s, const std::string& data_dir) {
  const std::string reward_model = (fs::path(s->dir) / kRewardNiqeModelFile).string();
  std::vector<std::string> scene_dirs;
  for (const std::string& scene : s->scenes) {
    scene_dirs.push_back((fs::path(data_dir) / scene).string());
  }
  s->reward = FitRewardNiqeModel(scene_dirs, reward_model);
  s->reward["file"] = reward_model;
  s->reward["sha256"] = Sha256File(reward_model);
}

Json TrainingJson(const Session& s) {
  const DeblurTrainingOptions& o = s.options;
  return {{"n0", StageJson(s.n0_summary)},
          {"ng", StageJson(s.ng_summary)},
          {"loss", "psnr_loss (NAFNet PSNRLoss: -PSNR of the batch, dB)"},
          {"optimizer",
           {{"type", "adamw"},
            {"lr", o.lr},
            {"lr_floor", o.lr_floor},
            {"schedule", "cosine"},
            {"weight_decay", o.weight_decay},
            {"betas", {o.beta1, o.beta2}},
            {"grad_clip_norm", o.grad_clip_norm}}},
          {"bootstrap", s.bootstrap}};
}

Json ResultsJson(const Session& s, const Json& config, int threads) {
  const std::string& dir = s.dir;
  const DeblurTrainingOptions& o = s.options;
  Json environment = EnvironmentJson(o.device);
  environment["threads"] = threads > 0 ? threads : NumThreads();
  const int64_t height = s.data.views.front().blurry.size(1),
                width = s.data.views.front().blurry.size(2);
  return {
      {"command", kCommandName},
      {"config_hash", s.hash},
      {"data_dir", config.at("data_dir")},
      {"preset", s.preset},
      {"seed", s.seed},
      {"render_input", RenderInputName(o.render_input)},
      {"validation", s.validation},
      {"training", TrainingJson(s)},
      {"sizes",
       {{"scenes", s.scenes.size()},
        {"train_views", s.data.train.size()},
        {"validation_views", s.data.validation.size()},
        {"image_size", {width, height}},
        {"crop_size", o.crop_size},
        {"batch_size", o.batch_size},
        {"n0_parameters", ParameterCount(*s.n0)},
        {"ng_parameters", ParameterCount(*s.ng)}}},
      {"weights",
       {{"n0", {{"file", WeightsPath(dir, "n0")}, {"sha256", Sha256File(WeightsPath(dir, "n0"))}}},
        {"ng", {{"file", WeightsPath(dir, "ng")}, {"sha256", Sha256File(WeightsPath(dir, "ng"))}}},
        {"reward_niqe_model", s.reward}}},
      {"timings",
       {{"load_seconds", s.load_seconds},
        {"n0_train_seconds", s.n0_summary.seconds},
        {"ng_train_seconds", s.ng_summary.seconds},
        {"bootstrap_seconds", s.bootstrap_seconds},
        {"validation_seconds", s.validation_seconds},
        {"session_seconds", Seconds(s.start)},
        {"peak_memory_bytes", PeakMemory()}}},
      {"environment", environment}};
}

}  // namespace

Json ResolveDeblurConfig(const TrainDeblurRequest& request) {
  request.Check();
  Json options = DeblurTrainingOptionsToJson(DeblurPreset(request.preset));
  for (const std::string& assignment : request.overrides) {
    WSNERF_USER_CHECK(assignment.find('=') != std::string::npos, "--set '", assignment,
                      "': expected key=value");
    const std::string key = assignment.substr(0, assignment.find('='));
    ApplyOverride(&options, assignment, /*allow_new=*/key.rfind("bootstrap_trainer.", 0) == 0);
  }
  if (!request.render_input.empty()) options["render_input"] = request.render_input;
  DeblurTrainingOptions resolved;
  ReadDeblurTrainingOptions(options, "--set", &resolved);
  resolved.Check();
  if (resolved.render_input == RenderInput::kBootstrap) {
    // Complete the field options so that the hash covers everything the fit depends on.
    resolved.bootstrap_trainer =
        TrainerOptionsToJson(BootstrapTrainerOptions(resolved.bootstrap_trainer));
  }
  const std::string data_dir = fs::absolute(request.data_dir).lexically_normal().string();
  Json config = {{"command", kCommandName},
                 {"data_dir", data_dir},
                 {"scenes", FindDeblurTrainingScenes(data_dir)},
                 {"preset", request.preset},
                 {"seed", request.seed},
                 {"options", DeblurTrainingOptionsToJson(resolved)}};
  config["config_hash"] = ConfigHash(config);
  return config;
}

TrainDeblurOutcome TrainDeblur(const TrainDeblurRequest& request) {
  const Json config = ResolveDeblurConfig(request);
  const std::string hash = config.at("config_hash");
  const std::string dir = request.out_dir;
  TrainDeblurOutcome outcome;
  outcome.results_path = RunResultsPath(dir);
  if (std::optional<Json> done = ReadDoneResults(dir, hash)) {
    outcome.skipped = true;
    outcome.finished = true;
    outcome.results = std::move(*done);
    return outcome;
  }
  ClaimRunFolder(dir, config, DeblurFolderOptions(request));
  const RunLogFile log_file(dir);

  Session session = StartSession(config, dir, request.preset);
  MakeNetworks(&session);
  if (!TrainNetworks(&session, request.stop_after_steps)) return outcome;
  ValidateNetworks(&session);
  FitReward(&session, config.at("data_dir").get<std::string>());
  const Json results = ResultsJson(session, config, request.threads);
  WriteJsonFile(outcome.results_path, results);  // last, atomically
  outcome.finished = true;
  outcome.results = results;
  return outcome;
}

DeblurExecutors LoadDeblurExecutors(const std::string& folder) {
  const std::string results_path = RunResultsPath(folder), config_path = RunConfigPath(folder);
  WSNERF_USER_CHECK(fs::exists(results_path) && fs::exists(config_path), folder,
                    ": not a finished train-deblur folder (no results.json/config.json); run "
                    "`wsnerf train-deblur --out ",
                    folder, "` to completion first");
  const Json config = ReadJsonFile(config_path);
  const Json results = ReadJsonFile(results_path);
  WSNERF_USER_CHECK(config.value("command", "") == kCommandName &&
                        results.value("config_hash", "") == config.value("config_hash", "-"),
                    folder,
                    ": results.json does not belong to its config.json (an unfinished "
                    "re-run?); run `wsnerf train-deblur` on it to completion");
  DeblurTrainingOptions options;
  ReadDeblurTrainingOptions(config.at("options"), config_path, &options);
  options.Check();
  DeblurExecutors out;
  out.n0 = NafNet(options.n0);
  out.ng = NafNet(options.ng);
  const Json n0 = LoadNafNetWeights(*out.n0, WeightsPath(folder, "n0"));
  const Json ng = LoadNafNetWeights(*out.ng, WeightsPath(folder, "ng"));
  for (const auto& [name, record] : {std::pair<std::string, Json>{"n0", n0}, {"ng", ng}}) {
    const std::string recorded = results["weights"][name].value("sha256", "");
    WSNERF_FILE_CHECK(recorded == record.at("sha256").get<std::string>(), WeightsPath(folder, name),
                      "sha256 differs from the one results.json "
                      "recorded (the file was replaced after training)");
  }
  out.n0->eval();
  out.ng->eval();
  out.record = Json{{"folder", fs::absolute(folder).lexically_normal().string()},
                    {"config_hash", config.at("config_hash")},
                    {"n0", n0},
                    {"ng", ng}};
  return out;
}

}  // namespace wsnerf
