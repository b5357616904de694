#include "core/weights.h"

#include <cstdlib>
#include <filesystem>

#include "core/sha256.h"

namespace wsnerf {

const std::vector<KnownWeight>& KnownWeights() {
  static const std::vector<KnownWeight> kKnown = {
      {"lpips_alex.safetensors", "LPIPS v0.1 (alex): trunk + lin layers"},
      {"lpips_vgg.safetensors", "LPIPS v0.1 (vgg): trunk + lin layers"},
      {"arniqa_koniq.onnx", "ARNIQA encoder (ResNet-50 without fc, ONNX)"},
      {"arniqa_koniq.regressor.json", "ARNIQA KonIQ linear regressor and score range"},
      {"niqe_modelparameters.mat", "NIQE pristine model (official release)"},
      {"dinov2_vits14.safetensors", "DINOv2 ViT-S/14 (world-state observer)"},
      {"nafnet_single.safetensors", "NAFNet single-image deblurring executor N0"},
      {"nafnet_guided.safetensors", "NAFNet RF-guided executor Ng"},
      {"nafnet_gopro.safetensors", "NAFNet-GoPro official weights"},
  };
  return kKnown;
}

std::string ResolveModelsDir(const std::string& option) {
  if (!option.empty()) return option;
  if (const char* env = std::getenv("WSNERF_MODELS")) return env;
  return "";
}

std::optional<std::string> FindWeightFile(const std::string& models_dir,
                                          const std::string& file_name) {
  if (models_dir.empty()) return std::nullopt;
  std::error_code ec;
  const std::filesystem::path path = std::filesystem::path(models_dir) / file_name;
  if (std::filesystem::is_regular_file(path, ec)) return path.string();
  return std::nullopt;
}

Json WeightsRecord(const std::optional<std::string>& path) {
  if (!path) return "absent";
  return Json{{"file", *path}, {"sha256", Sha256File(*path)}};
}

Json WeightsRecordRandomInit(uint64_t seed) { return Json{{"random-init", true}, {"seed", seed}}; }

}  // namespace wsnerf
