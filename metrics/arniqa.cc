#include "metrics/arniqa.h"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include <cmath>
#include <filesystem>
#include <mutex>

#include "core/error.h"
#include "core/sha256.h"
#include "core/weights.h"

namespace wsnerf {

namespace {

constexpr float kImagenetMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kImagenetStd[3] = {0.229f, 0.224f, 0.225f};

// PIL's bicubic filter (a = -0.5) and support 2.
double PilBicubic(double x) {
  constexpr double a = -0.5;
  if (x < 0.0) x = -x;
  if (x < 1.0) return ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0;
  if (x < 2.0) return (((x - 5.0) * x + 8.0) * x - 4.0) * a;
  return 0.0;
}

// PIL ImagingResample coefficients for one axis (antialiased when downscaling).
std::vector<std::vector<std::pair<int64_t, double>>> PilCoefficients(int64_t in, int64_t out) {
  const double scale = static_cast<double>(in) / static_cast<double>(out);
  const double filterscale = std::max(scale, 1.0);
  const double support = 2.0 * filterscale;
  std::vector<std::vector<std::pair<int64_t, double>>> coeffs(out);
  for (int64_t xx = 0; xx < out; ++xx) {
    const double center = (static_cast<double>(xx) + 0.5) * scale;
    int64_t xmin = static_cast<int64_t>(center - support + 0.5);  // C truncation, as PIL
    if (xmin < 0) xmin = 0;
    int64_t xmax = static_cast<int64_t>(center + support + 0.5);
    if (xmax > in) xmax = in;
    double total = 0.0;
    std::vector<double> w;
    for (int64_t x = xmin; x < xmax; ++x) {
      w.push_back(PilBicubic((static_cast<double>(x) - center + 0.5) / filterscale));
      total += w.back();
    }
    for (int64_t x = xmin; x < xmax; ++x) {
      const double v = total != 0.0 ? w[x - xmin] / total : 0.0;
      coeffs[xx].push_back({x, v});
    }
  }
  return coeffs;
}

}  // namespace

ArniqaDownscale ParseArniqaDownscale(const std::string& name) {
  return ParseEnum<ArniqaDownscale>(name, "ARNIQA downscale method");
}

std::string ArniqaDownscaleName(ArniqaDownscale method) {
  return EnumName(method);
}

at::Tensor ArniqaDownscaleImage(const at::Tensor& hwc, ArniqaDownscale method) {
  WSNERF_USER_CHECK(hwc.dim() == 3 && hwc.size(0) >= 2 && hwc.size(1) >= 2,
                    "arniqa: image must be HxWxC with H, W >= 2, got ", hwc.sizes());
  at::Tensor src = hwc.to(at::kCPU, at::kDouble).contiguous();
  const int64_t h = src.size(0), w = src.size(1), c = src.size(2);
  const int64_t oh = h / 2, ow = w / 2;
  at::Tensor out = at::empty({oh, ow, c}, src.options());
  const double* p = src.data_ptr<double>();
  double* q = out.data_ptr<double>();
  if (method == ArniqaDownscale::kBilinear) {
    // F.interpolate(scale_factor=0.5, align_corners=False): source coordinate 2 i + 0.5, i.e.
    // the mean of pixels 2i and 2i+1 on each axis (the scale factor, not the size ratio, is used
    // for odd sizes too).
    for (int64_t y = 0; y < oh; ++y) {
      for (int64_t x = 0; x < ow; ++x) {
        for (int64_t k = 0; k < c; ++k) {
          const double a = p[((2 * y) * w + 2 * x) * c + k];
          const double b = p[((2 * y) * w + 2 * x + 1) * c + k];
          const double d = p[((2 * y + 1) * w + 2 * x) * c + k];
          const double e = p[((2 * y + 1) * w + 2 * x + 1) * c + k];
          q[(y * ow + x) * c + k] = 0.25 * (a + b + d + e);
        }
      }
    }
    return out.to(at::kFloat);
  }
  // PIL resize((w//2, h//2), BICUBIC): horizontal pass, then vertical pass.
  const auto cx = PilCoefficients(w, ow);
  const auto cy = PilCoefficients(h, oh);
  std::vector<double> tmp(static_cast<size_t>(h * ow * c), 0.0);
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < ow; ++x) {
      for (int64_t k = 0; k < c; ++k) {
        double s = 0.0;
        for (const auto& [sx, wt] : cx[x]) s += wt * p[(y * w + sx) * c + k];
        tmp[(y * ow + x) * c + k] = s;
      }
    }
  }
  for (int64_t y = 0; y < oh; ++y) {
    for (int64_t x = 0; x < ow; ++x) {
      for (int64_t k = 0; k < c; ++k) {
        double s = 0.0;
        for (const auto& [sy, wt] : cy[y]) s += wt * tmp[(sy * ow + x) * c + k];
        q[(y * ow + x) * c + k] = s;
      }
    }
  }
  return out.to(at::kFloat);
}

std::string ArniqaRegressorPathFor(const std::string& onnx_path) {
  std::filesystem::path p(onnx_path);
  p.replace_extension(".regressor.json");
  return p.string();
}

ArniqaRegressor ReadArniqaRegressor(const std::string& path) {
  const Json json = ReadJsonFile(path);
  WSNERF_FILE_CHECK(json.is_object() && json.value("format", "") == "wsnerf-arniqa-regressor",
                    path, "not an ARNIQA regressor (expected \"format\": \"wsnerf-arniqa-regressor\")");
  ArniqaRegressor r;
  r.path = path;
  r.sha256 = Sha256File(path);
  WSNERF_FILE_CHECK(json.contains("feature_dim") && json["feature_dim"].is_number_integer() &&
                        json["feature_dim"].get<int64_t>() > 0,
                    path, "field 'feature_dim' must be a positive integer");
  r.feature_dim = json["feature_dim"].get<int64_t>();
  WSNERF_FILE_CHECK(json.contains("weights") && json["weights"].is_array() &&
                        static_cast<int64_t>(json["weights"].size()) == 2 * r.feature_dim,
                    path, "field 'weights' must hold 2 * feature_dim = ", 2 * r.feature_dim,
                    " numbers");
  for (const Json& v : json["weights"]) {
    WSNERF_FILE_CHECK(v.is_number() && std::isfinite(v.get<double>()), path,
                      "field 'weights' has a non-number");
    r.weights.push_back(v.get<double>());
  }
  WSNERF_FILE_CHECK(json.contains("bias") && json["bias"].is_number(), path,
                    "field 'bias' must be a number");
  r.bias = json["bias"].get<double>();
  r.dataset = json.value("dataset", "");
  WSNERF_FILE_CHECK(json.contains("score_range") && json["score_range"].is_array() &&
                        json["score_range"].size() == 2 && json["score_range"][0].is_number() &&
                        json["score_range"][1].is_number(),
                    path, "field 'score_range' must be [lo, hi]");
  r.range_lo = json["score_range"][0].get<double>();
  r.range_hi = json["score_range"][1].get<double>();
  WSNERF_FILE_CHECK(r.range_hi > r.range_lo, path, "score_range must have hi > lo");
  if (json.contains("lower_better")) {
    WSNERF_FILE_CHECK(json["lower_better"].is_boolean(), path, "field 'lower_better' must be a bool");
    r.lower_better = json["lower_better"].get<bool>();
  }
  return r;
}

struct Arniqa::Net {
  cv::dnn::Net net;
  std::mutex mutex;  // cv::dnn::Net::forward is not re-entrant
};

Arniqa Arniqa::FromFiles(const std::string& onnx_path, const std::string& regressor_path,
                         const ArniqaOptions& options) {
  options.Check();
  WSNERF_FILE_CHECK(std::filesystem::is_regular_file(onnx_path), onnx_path,
                    "ARNIQA encoder file not found");
  Arniqa a;
  a.options_ = options;
  a.onnx_path_ = onnx_path;
  a.regressor_ = ReadArniqaRegressor(regressor_path);
  a.net_ = std::make_shared<Net>();
  try {
    a.net_->net = cv::dnn::readNetFromONNX(onnx_path);
  } catch (const cv::Exception& e) {
    std::string reason = std::string("OpenCV dnn cannot import this ONNX file: ") + e.what();
    if (reason.find("Identity") != std::string::npos) {
      reason += " (OpenCV 4.6 fails on Identity nodes that alias initializers; re-export with "
                "tools/export_weights.py, which strips them)";
    }
    throw FileError(onnx_path, reason);
  }
  WSNERF_FILE_CHECK(!a.net_->net.empty(), onnx_path, "empty network");
  a.net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  a.net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return a;
}

std::vector<float> Arniqa::EncoderFeature(const at::Tensor& hwc) const {
  WSNERF_USER_CHECK(hwc.dim() == 3 && hwc.size(2) == 3, "arniqa: image must be HxWx3, got ",
                    hwc.sizes());
  WSNERF_USER_CHECK(hwc.size(0) >= 16 && hwc.size(1) >= 16, "arniqa: encoder input ", hwc.size(0),
                    "x", hwc.size(1), " is too small (at least 16x16)");
  at::Tensor t = hwc.to(at::kCPU, at::kFloat).contiguous();
  WSNERF_USER_CHECK(at::isfinite(t).all().item<bool>(), "arniqa: non-finite pixel values");
  const int h = static_cast<int>(t.size(0)), w = static_cast<int>(t.size(1));
  const int sizes[4] = {1, 3, h, w};
  cv::Mat blob(4, sizes, CV_32F);
  const float* src = t.data_ptr<float>();
  float* dst = blob.ptr<float>();
  for (int c = 0; c < 3; ++c) {
    for (int i = 0; i < h * w; ++i) {
      dst[static_cast<size_t>(c) * h * w + i] = (src[i * 3 + c] - kImagenetMean[c]) / kImagenetStd[c];
    }
  }
  cv::Mat out;
  {
    std::lock_guard<std::mutex> lock(net_->mutex);
    try {
      net_->net.setInput(blob);
      out = net_->net.forward().clone();
    } catch (const cv::Exception& e) {
      throw FileError(onnx_path_, std::string("OpenCV dnn forward failed: ") + e.what());
    }
  }
  WSNERF_FILE_CHECK(out.total() == static_cast<size_t>(regressor_.feature_dim), onnx_path_,
                    "encoder output has ", out.total(), " values, the regressor expects ",
                    regressor_.feature_dim);
  const float* o = out.ptr<float>();
  return std::vector<float>(o, o + out.total());
}

double Arniqa::RawScore(const at::Tensor& hwc) const {
  WSNERF_USER_CHECK(hwc.dim() == 3 && hwc.size(0) >= 32 && hwc.size(1) >= 32,
                    "arniqa: image must be HxWx3 and at least 32x32, got ", hwc.sizes());
  const std::vector<float> full = EncoderFeature(hwc);
  const std::vector<float> half =
      EncoderFeature(ArniqaDownscaleImage(hwc, options_.downscale));
  // F.normalize(dim=1): x / max(||x||, 1e-12).
  auto norm = [](const std::vector<float>& f) {
    double s = 0.0;
    for (float v : f) s += static_cast<double>(v) * v;
    return std::max(std::sqrt(s), 1e-12);
  };
  const double n_full = norm(full), n_half = norm(half);
  const int64_t d = regressor_.feature_dim;
  double s = regressor_.bias;
  for (int64_t i = 0; i < d; ++i) {
    s += regressor_.weights[i] * (full[i] / n_full);
    s += regressor_.weights[d + i] * (half[i] / n_half);
  }
  return s;
}

double Arniqa::Score(const at::Tensor& hwc) const {
  const double s = RawScore(hwc);
  const double scaled = (s - regressor_.range_lo) / (regressor_.range_hi - regressor_.range_lo);
  return regressor_.lower_better ? 1.0 - scaled : scaled;
}

Json Arniqa::Record() const {
  Json j;
  j["onnx"] = WeightsRecord(onnx_path_);
  j["regressor"] = WeightsRecord(regressor_.path);
  j["dataset"] = regressor_.dataset;
  j["score_range"] = {regressor_.range_lo, regressor_.range_hi};
  j["downscale"] = ArniqaDownscaleName(options_.downscale);
  return j;
}

}  // namespace wsnerf
