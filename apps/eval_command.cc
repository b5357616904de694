// wsnerf eval: evaluates a folder of renders against a folder of ground truth (paired by file
// stem) under one protocol (or a list of metrics, onnx:FILE included), prints a table and writes
// results.json.

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/weights.h"
#include "metrics/image_set.h"
#include "metrics/protocol.h"

namespace wsnerf {

namespace {

struct EvalArgs {
  std::string pred_dir, gt_dir, protocol = "blurrf", out, models;
  std::string niqe_gray = "rgb2gray", arniqa_downscale = "bilinear";
  std::vector<std::string> metrics;
  MetricResources resources;
  int threads = 0;
};

void AddEvalOptions(CLI::App& app, EvalArgs* args) {
  MetricResources& resources = args->resources;
  app.add_option("--pred", args->pred_dir, "Folder of rendered images")->required();
  app.add_option("--gt", args->gt_dir, "Folder of ground-truth images (not needed for 'real')");
  CLI::Option* protocol_option =
      app.add_option("--protocol", args->protocol, "blurrf | nerfbaselines | real | all")
          ->capture_default_str();
  app.add_option("--metrics", args->metrics,
                 "Comma-separated metrics instead of a protocol (registered names, or "
                 "onnx:FILE for any no-reference ONNX model with its JSON beside it)")
      ->delimiter(',')
      ->excludes(protocol_option);
  app.add_option("--out", args->out, "Write results JSON here (atomically)");
  app.add_option("--models", args->models, "Folder with weight files (default: $WSNERF_MODELS)");
  app.add_option("--lpips-alex", resources.lpips_alex_path, "LPIPS alex safetensors file");
  app.add_option("--lpips-vgg", resources.lpips_vgg_path, "LPIPS vgg safetensors file");
  app.add_option("--arniqa", resources.arniqa_path,
                 "ARNIQA encoder .onnx (its <stem>.regressor.json must sit beside it)");
  app.add_option("--niqe-model", resources.niqe_model_path,
                 "NIQE pristine model: official modelparameters.mat or a niqe-fit .json "
                 "(default: --models' niqe_modelparameters.mat, else the shipped official one)");
  app.add_option("--niqe-block-size", resources.niqe.block_size,
                 "NIQE block side at full scale (the official model is fitted at 96)")
      ->capture_default_str()
      ->check(CLI::Range(8, 4096));
  app.add_option("--niqe-gray", args->niqe_gray, "NIQE gray conversion: rgb2gray | ycbcr")
      ->capture_default_str();
  app.add_option("--arniqa-downscale", args->arniqa_downscale,
                 "ARNIQA half scale: bilinear | bicubic")
      ->capture_default_str();
  AddThreadsOption(app, &args->threads);
}

// Every render, with its ground truth when there is a --gt folder.
std::vector<ImagePair> PairsToEvaluate(const EvalArgs& args) {
  if (!args.gt_dir.empty()) return PairImagesByStem(args.pred_dir, args.gt_dir);
  std::vector<ImagePair> pairs;
  for (const auto& [stem, path] : ListImagesByStem(args.pred_dir))
    pairs.push_back({stem, path, ""});
  return pairs;
}

void EvaluatePairs(const MetricEvaluator& evaluator, const std::vector<ImagePair>& pairs,
                   EvaluationSummary* summary) {
  Progress progress("eval", static_cast<int64_t>(pairs.size()), "images", stderr);
  int64_t done = 0;
  for (const ImagePair& pair : pairs) {
    const Image pred = ReadImage(pair.pred_path);
    std::optional<Image> gt;
    if (!pair.gt_path.empty()) {
      gt = ReadImage(pair.gt_path);
      WSNERF_USER_CHECK(pred.Width() == gt->Width() && pred.Height() == gt->Height() &&
                            pred.Channels() == gt->Channels(),
                        "image sizes differ for '", pair.stem, "': ", pair.pred_path, " is ",
                        pred.Width(), "x", pred.Height(), "x", pred.Channels(), ", ", pair.gt_path,
                        " is ", gt->Width(), "x", gt->Height(), "x", gt->Channels());
    }
    try {
      summary->Add(pair.stem, evaluator.Evaluate(pred, gt ? &*gt : nullptr));
    } catch (const FileError&) {
      throw;
    } catch (const UserError& e) {
      throw FileError(pair.pred_path, e.what());
    }
    progress.Update(++done);
  }
  progress.Finish();
}

Json EvalResultJson(const EvalArgs& args, const EvaluationSummary& summary) {
  Json result = summary.ToJson();
  result["pred_dir"] = args.pred_dir;
  result["pred"] = ImageSetHash(ListImagesByStem(args.pred_dir));
  if (!args.gt_dir.empty()) {
    result["gt_dir"] = args.gt_dir;
    result["gt"] = ImageSetHash(ListImagesByStem(args.gt_dir));
  }
  result["options"] = {{"niqe_gray", args.niqe_gray},
                       {"niqe_block_size", args.resources.niqe.block_size},
                       {"arniqa_downscale", args.arniqa_downscale}};
  result["environment"] = EnvironmentJson("cpu");
  return result;
}

int Evaluate(EvalArgs& args) {
  ApplyThreads(args.threads);
  const Protocol proto =
      args.metrics.empty() ? FindProtocol(args.protocol) : CustomProtocol(args.metrics);
  MetricResources& resources = args.resources;
  resources.models_dir = ResolveModelsDir(args.models);
  resources.niqe.gray = ParseNiqeGray(args.niqe_gray);
  resources.arniqa.downscale = ParseArniqaDownscale(args.arniqa_downscale);
  WSNERF_USER_CHECK(!proto.needs_reference || !args.gt_dir.empty(), "protocol '", proto.name,
                    "' compares against ground truth: pass --gt DIR (or choose no-reference "
                    "metrics)");
  const std::vector<ImagePair> pairs = PairsToEvaluate(args);
  const MetricEvaluator evaluator(proto, resources);
  EvaluationSummary summary(evaluator);
  EvaluatePairs(evaluator, pairs, &summary);
  const Json result = EvalResultJson(args, summary);
  std::printf("protocol %s: %s\n%s", proto.name.c_str(), proto.description.c_str(),
              summary.Table().c_str());
  for (const std::string& m : proto.metrics) {
    if (evaluator.IsAbsent(m)) {
      std::printf("%s: absent (no weights found; see tools/README.md)\n", m.c_str());
    }
  }
  if (!args.out.empty()) {
    WriteJsonFile(args.out, result);
    std::printf("wrote %s\n", args.out.c_str());
  }
  return kExitOk;
}

}  // namespace

int RunEvalCommand(int argc, char** argv) {
  CLI::App app(
      "Evaluate renders against ground truth with the metric conventions of a protocol "
      "(pairs files by stem; LPIPS/ARNIQA are 'absent' without their weights; NIQE uses the "
      "official model shipped with wsnerf unless --niqe-model/--models names another)",
      argv[0]);
  EvalArgs args;
  AddEvalOptions(app, &args);
  return ParseAndRun(app, argc, argv, [&] { return Evaluate(args); });
}

}  // namespace wsnerf
