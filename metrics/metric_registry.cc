#include "metrics/metric_registry.h"

#include <filesystem>

#include "core/error.h"
#include "metrics/onnx_nriqa.h"

namespace wsnerf {

const std::vector<MetricInfo>& MetricRegistry() {
  using M = MetricMode;
  using D = MetricDirection;
  static const std::vector<MetricInfo> kMetrics = {
      {"psnr", "PSNR", M::kFullReference, D::kHigherIsBetter,
       "10 log10(1/MSE), MSE pooled over pixels and channels, [0,1] (skimage, Deblur-NeRF)", ""},
      {"psnr_chmean", "PSNR(ch)", M::kFullReference, D::kHigherIsBetter,
       "mean of per-channel PSNRs (3DGS image_utils.psnr, DeepDeblurRF)", ""},
      {"ssim_deblurnerf", "SSIM", M::kFullReference, D::kHigherIsBetter,
       "Deblur-NeRF/BAD-NeRF metrics.py: [-1,1], skimage<=0.19 defaults (uniform 7, sample cov, "
       "range 2), mean over channels",
       ""},
      {"ssim_gauss", "SSIM", M::kFullReference, D::kHigherIsBetter,
       "Gaussian 11/1.5, population covariance, range 1, valid, mean over RGB (pytorch_msssim, "
       "nerfbaselines)",
       ""},
      {"ssim_matlab", "SSIM(M)", M::kFullReference, D::kHigherIsBetter,
       "MATLAB ssim_index.m on rgb2gray of the 8-bit image, L=255, Gaussian 11 valid", ""},
      {"lpips_alex", "LPIPS", M::kFullReference, D::kLowerIsBetter,
       "LPIPS v0.1 AlexNet (richzhang/PerceptualSimilarity), inputs in [-1,1]",
       "lpips_alex.safetensors"},
      {"lpips_vgg", "LPIPS(vgg)", M::kFullReference, D::kLowerIsBetter,
       "LPIPS v0.1 VGG16 (richzhang/PerceptualSimilarity), inputs in [-1,1]",
       "lpips_vgg.safetensors"},
      {"niqe", "NIQE", M::kNoReference, D::kLowerIsBetter,
       "official MATLAB release (utlive/niqe): rgb2gray rounded, 96x96 blocks, pristine model",
       "niqe_modelparameters.mat"},
      {"arniqa", "ARNIQA", M::kNoReference, D::kHigherIsBetter,
       "ARNIQA ResNet-50 two scales, KonIQ regressor, (s-1)/99 (pyiqa default)",
       "arniqa_koniq.onnx"},
  };
  return kMetrics;
}

const MetricInfo& FindMetric(const std::string& name) {
  std::string known;
  for (const MetricInfo& m : MetricRegistry()) {
    if (m.name == name) return m;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  throw UserError("unknown metric '" + name + "' (known: " + known + ", or onnx:FILE)");
}

MetricInfo DescribeMetric(const std::string& name) {
  if (!IsOnnxMetricName(name)) return FindMetric(name);
  const std::string path = OnnxMetricPath(name);
  WSNERF_FILE_CHECK(std::filesystem::is_regular_file(path), path, "ONNX metric model not found");
  const OnnxNriqaConfig config = ReadOnnxNriqaConfig(OnnxNriqaConfigPathFor(path));
  return {name,
          config.name,
          MetricMode::kNoReference,
          config.higher_is_better ? MetricDirection::kHigherIsBetter
                                  : MetricDirection::kLowerIsBetter,
          "generic ONNX NR-IQA model run by OpenCV dnn, conventions from " + config.path,
          path};
}

bool HigherIsBetter(const std::string& metric) {
  return DescribeMetric(metric).direction == MetricDirection::kHigherIsBetter;
}

}  // namespace wsnerf
