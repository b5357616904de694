#include "methods/guided_methods.h"

#include <filesystem>

#include "core/error.h"
#include "methods/deepdeblurrf_hooks.h"
#include "networks/deblur_training.h"
#include "networks/guide_targets.h"
#include "networks/nafnet.h"
#include "networks/reward_model.h"
#include "ws_nerf/ws_nerf_controller.h"

namespace wsnerf {
namespace {

// N0 and Ng bound as the plain functions GuideTargets calls (whole images, no gradient).
std::unique_ptr<GuideTargets> BindExecutors(const DeblurExecutors& executors) {
  NafNet n0 = executors.n0, ng = executors.ng;
  return std::make_unique<GuideTargets>(
      [n0](const at::Tensor& blurry) mutable { return RunNafNet(*n0, blurry); },
      [ng](const at::Tensor& blurry, const at::Tensor& render) mutable {
        return RunNafNet(*ng, blurry, render);
      });
}

}  // namespace

std::string ExecutorsFolder(const MethodContext& context, const std::string& method) {
  const std::string folder = context.method_options.value("executors", std::string());
  WSNERF_USER_CHECK(!folder.empty(), "method '", method,
                    "' needs the 2D executors N0 and Ng: train them with `wsnerf train-deblur "
                    "--data DATA --out DIR` (DATA: a `wsnerf generate` folder with training "
                    "scenes) and pass --set method_options.executors=DIR (`wsnerf quick` does this)");
  WSNERF_USER_CHECK(std::filesystem::is_directory(folder), folder,
                    ": method_options.executors is not a folder");
  return folder;
}

namespace {

constexpr const char* kOptionsContext = "config.json: method_options";

Json WithExecutors(Json resolved, const Json& given) {
  resolved["executors"] = given.value("executors", std::string());
  return resolved;
}

}  // namespace

Json ResolveDeepDeblurRfOptions(const Json& method_options) {
  return WithExecutors(
      DeepDeblurRfOptionsToJson(ReadDeepDeblurRfOptions(method_options, kOptionsContext)),
      method_options);
}

Json ResolveWsNerfOptions(const std::string& variant, const Json& method_options) {
  Json given = method_options;
  given["variant"] = variant;
  return WithExecutors(WsNerfOptionsToJson(ReadWsNerfOptions(given, kOptionsContext)),
                       method_options);
}

std::shared_ptr<TrainerHooks> MakeDeepDeblurRfHooks(const Scene&, const TrainerOptions&,
                                                    const MethodContext& context) {
  const DeepDeblurRfOptions options =
      ReadDeepDeblurRfOptions(context.method_options, "config.json: method_options");
  DeblurExecutors executors = LoadDeblurExecutors(ExecutorsFolder(context, "deepdeblurrf"));
  return std::make_shared<DeepDeblurRfHooks>(options, BindExecutors(executors), executors.record);
}

std::shared_ptr<TrainerHooks> MakeWsNerfHooks(const std::string& variant, const Scene&,
                                              const TrainerOptions&, const MethodContext& context) {
  Json method_options = context.method_options;
  method_options["variant"] = variant;
  WsNerfOptions options = ReadWsNerfOptions(method_options, "config.json: method_options");
  const std::string folder = ExecutorsFolder(context, "ws-nerf");
  DeblurExecutors executors = LoadDeblurExecutors(folder);
  if (options.reward.scorer == "niqe" && options.reward.niqe_model.empty()) {
    // The reward's pristine model was fitted on the same training scenes as the executors.
    const std::string model = (std::filesystem::path(folder) / kRewardNiqeModelFile).string();
    WSNERF_USER_CHECK(std::filesystem::exists(model), folder, ": lacks the reward's NIQE model ",
                      kRewardNiqeModelFile, " (made by `wsnerf train-deblur`; re-run it) or set "
                      "method_options.reward.niqe_model");
    options.reward.niqe_model = model;
    options.reward.niqe_block_size = kRewardNiqeBlockSize;
  }
  return std::make_shared<WsNerfController>(options, BindExecutors(executors), executors.record,
                                            context.models_dir, context.seed);
}

}  // namespace wsnerf
