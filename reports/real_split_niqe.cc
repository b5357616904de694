#include "reports/real_split_niqe.h"

#include <algorithm>
#include <filesystem>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/generator.h"
#include "metrics/niqe_bundled_model.h"
#include "metrics/niqe_ordering.h"
#include "networks/reward_model.h"
#include "reports/matrix.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

std::vector<std::string> SubFolders(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_directory()) out.push_back(entry.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Pools the per-scene checks of the split into one record (views keyed "scene/stem").
Json PooledOrdering(const std::vector<std::string>& scenes, const NiqeModel& model, int block) {
  NiqeOptions options;
  options.block_size = block;
  NiqeOrdering pooled;
  for (const std::string& scene : scenes) {
    NiqeOrdering one = CheckNiqeOrdering(RealSharpCheckDir(scene), scene + "/blur", model, options);
    for (NiqeOrderingView& v : one.views) {
      v.stem = fs::path(scene).filename().string() + "/" + v.stem;
      pooled.views.push_back(v);
    }
  }
  Json j = pooled.ToJson();
  j["block_size"] = block;
  return j;
}

}  // namespace

RealSplitNiqe PrepareRealSplitNiqe(const std::string& data_dir) {
  RealSplitNiqe out;
  const fs::path data(data_dir);
  const std::vector<std::string> scenes = SubFolders(data / "real" / "test");
  if (scenes.empty()) return out;
  const std::vector<std::string> training = SubFolders(data / "motion" / "train");
  WSNERF_USER_CHECK(!training.empty(), data_dir, ": the real-like split is scored with a NIQE "
                    "model fitted on motion/train scenes, and there are none (generate them)");
  for (const std::string& scene : scenes) {
    WSNERF_USER_CHECK(fs::is_directory(RealSharpCheckDir(scene)), RealSharpCheckDir(scene),
                      ": missing (the real-like split's sharp views; generate the data again)");
  }
  CreateDirectories((data / "niqe").string());
  out.model_path = (data / "niqe" / "real_split_b32.json").string();
  out.block_size = kRewardNiqeBlockSize;
  FitGeneratedNiqeModel(training, out.model_path, "NIQE of the real-like split's renders");
  out.ordering = PooledOrdering(scenes, ReadNiqeModel(out.model_path), out.block_size);
  if (const auto official = BundledNiqeModelPath())
    out.official_ordering = PooledOrdering(scenes, ReadNiqeModel(*official), 96);
  // The check travels with the model, so every results.json scored by it says how it held.
  Json model = ReadJsonFile(out.model_path);
  model["info"]["real_split_ordering"] = {
      {"views", out.ordering["views"]},
      {"sharp_below_blurry", out.ordering["sharp_below_blurry"]},
      {"min_margin", out.ordering["min_margin"]},
      {"official_96px_sharp_below_blurry",
       out.official_ordering.value("sharp_below_blurry", Json(nullptr))}};
  WriteJsonFile(out.model_path, model);
  WriteJsonFile((data / "niqe" / "real_split_ordering.json").string(),
                {{"model", out.model_path},
                 {"in_domain", out.ordering},
                 {"official_96px", out.official_ordering}});
  return out;
}

void UseRealSplitNiqe(const RealSplitNiqe& niqe, MatrixSpec* spec) {
  if (niqe.model_path.empty()) return;
  for (MatrixDataset& d : spec->datasets) {
    if (d.name != "real") continue;
    const bool has_model = std::any_of(d.overrides.begin(), d.overrides.end(), [](const auto& o) {
      return o.rfind("evaluation.niqe_model=", 0) == 0;
    });
    if (has_model) continue;
    d.overrides.push_back("evaluation.niqe_model=" + niqe.model_path);
    d.overrides.push_back("evaluation.niqe_block_size=" + std::to_string(niqe.block_size));
  }
}

}  // namespace wsnerf
