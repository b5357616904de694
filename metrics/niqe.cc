#include "metrics/niqe.h"

#include <Eigen/SVD>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/gaussian_window.h"
#include "core/image_io.h"
#include "core/mat_file.h"

namespace wsnerf {

namespace {

constexpr int kNumFeatures = 36;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

cv::Mat ToMat(const Eigen::MatrixXd& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

// fspecial('gaussian', 7, 7/6) as a normalised 1-D factor (the 2-D window is its outer product;
// no entry falls below eps * max, so MATLAB's zeroing step changes nothing).
cv::Mat NiqeKernel1d() { return cv::Mat(GaussianWindow1d(7, 7.0 / 6.0), /*copyData=*/true); }

// |im - mu| at or below this fraction of max(1, |im|) is round-off, and the MSCN value there is
// exactly 0, its value in exact arithmetic. That happens in windows of constant intensity (or
// exactly symmetric ones), where any filter leaves +-1e-14 whose sign its summation order
// decides; the AGGD fits count such a value on the left, the right or nowhere by that sign
// alone, which moved NIQE by up to 5% (TID2013 I19) between filter implementations. Measured
// on the five TID2013 images (relative to max(1, |im|)): the values zeroed are at most 5.6e-16,
// the smallest kept is 8.7e-11; the threshold sits 1800x above the one and 87x below the other.
constexpr double kMscnRoundOff = 1e-12;

// MSCN coefficients and the local sigma (computeMSCN of the release, C = 1).
void Mscn(const cv::Mat& im, cv::Mat* structdis, cv::Mat* sigma) {
  static const cv::Mat kernel = NiqeKernel1d();
  cv::Mat mu, mu2;
  cv::sepFilter2D(im, mu, CV_64F, kernel, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::sepFilter2D(im.mul(im), mu2, CV_64F, kernel, kernel, cv::Point(-1, -1), 0.0,
                  cv::BORDER_REPLICATE);
  *sigma = cv::Mat(im.size(), CV_64F);
  *structdis = cv::Mat(im.size(), CV_64F);
  for (int r = 0; r < im.rows; ++r) {
    const double* pi = im.ptr<double>(r);
    const double* pm = mu.ptr<double>(r);
    const double* pm2 = mu2.ptr<double>(r);
    double* ps = sigma->ptr<double>(r);
    double* pd = structdis->ptr<double>(r);
    for (int c = 0; c < im.cols; ++c) {
      ps[c] = std::sqrt(std::abs(pm2[c] - pm[c] * pm[c]));
      const double centred = pi[c] - pm[c];
      const bool round_off = std::abs(centred) <= kMscnRoundOff * std::max(1.0, std::abs(pi[c]));
      pd[c] = round_off ? 0.0 : centred / (ps[c] + 1.0);
    }
  }
}

// r_gam of estimateaggdparam.m on gam = 0.2:0.001:10.
struct AggdTable {
  std::vector<double> gam, r_gam;
  AggdTable() {
    const int n = 9801;
    gam.resize(n);
    r_gam.resize(n);
    for (int k = 0; k < n; ++k) {
      const double g = 0.2 + 0.001 * k;
      gam[k] = g;
      const double g2 = std::tgamma(2.0 / g);
      r_gam[k] = g2 * g2 / (std::tgamma(1.0 / g) * std::tgamma(3.0 / g));
    }
  }
};

// computefeature.m on one block (row-major, rows x cols).
void BlockFeatures(const std::vector<double>& block, int rows, int cols, double* feat) {
  AggdFit fit = EstimateAggd(block.data(), static_cast<int64_t>(block.size()));
  feat[0] = fit.alpha;
  feat[1] = (fit.beta_left + fit.beta_right) / 2.0;
  // circshift by [0 1; 1 0; 1 1; -1 1]: products of each value with its right, lower,
  // lower-right and upper-right neighbour, wrapping inside the block. The product set does not
  // depend on the shift direction.
  const int shifts[4][2] = {{0, 1}, {1, 0}, {1, 1}, {-1, 1}};
  std::vector<double> pair(block.size());
  for (int s = 0; s < 4; ++s) {
    const int dr = shifts[s][0], dc = shifts[s][1];
    for (int r = 0; r < rows; ++r) {
      const int rs = ((r - dr) % rows + rows) % rows;
      for (int c = 0; c < cols; ++c) {
        const int cs = ((c - dc) % cols + cols) % cols;
        pair[static_cast<size_t>(r) * cols + c] =
            block[static_cast<size_t>(r) * cols + c] * block[static_cast<size_t>(rs) * cols + cs];
      }
    }
    fit = EstimateAggd(pair.data(), static_cast<int64_t>(pair.size()));
    const double mean_param =
        (fit.beta_right - fit.beta_left) * (std::tgamma(2.0 / fit.alpha) / std::tgamma(1.0 / fit.alpha));
    feat[2 + 4 * s + 0] = fit.alpha;
    feat[2 + 4 * s + 1] = mean_param;
    feat[2 + 4 * s + 2] = fit.beta_left;
    feat[2 + 4 * s + 3] = fit.beta_right;
  }
}

// Features of all blocks of one scale, block order row-major over the block grid.
void ScaleFeatures(const cv::Mat& structdis, int block, int block_rows, int block_cols,
                   Eigen::MatrixXd* feats, int column_offset) {
  cv::parallel_for_(cv::Range(0, block_rows * block_cols), [&](const cv::Range& range) {
    std::vector<double> values(static_cast<size_t>(block) * block);
    double feat[18];
    for (int b = range.start; b < range.end; ++b) {
      const int br = b / block_cols, bc = b % block_cols;
      for (int r = 0; r < block; ++r) {
        const double* src = structdis.ptr<double>(br * block + r) + bc * block;
        std::copy(src, src + block, values.begin() + static_cast<size_t>(r) * block);
      }
      BlockFeatures(values, block, block, feat);
      for (int f = 0; f < 18; ++f) (*feats)(b, column_offset + f) = feat[f];
    }
  });
}

bool RowFinite(const Eigen::MatrixXd& m, int64_t r) {
  for (int64_t c = 0; c < m.cols(); ++c) {
    if (!std::isfinite(m(r, c))) return false;
  }
  return true;
}

// nanmean (per column, ignoring NaN) and nancov (rows with a NaN dropped, N-1 normalisation;
// a single row gives zeros, as MATLAB's cov) of a feature matrix.
void NanMeanCov(const Eigen::MatrixXd& feat, Eigen::VectorXd* mean, Eigen::MatrixXd* cov,
                int64_t* complete_rows) {
  const int64_t n = feat.rows(), d = feat.cols();
  *mean = Eigen::VectorXd::Zero(d);
  for (int64_t c = 0; c < d; ++c) {
    double sum = 0.0;
    int64_t count = 0;
    for (int64_t r = 0; r < n; ++r) {
      if (!std::isnan(feat(r, c))) {
        sum += feat(r, c);
        ++count;
      }
    }
    (*mean)(c) = count > 0 ? sum / static_cast<double>(count) : kNan;
  }
  std::vector<int64_t> rows;
  for (int64_t r = 0; r < n; ++r) {
    if (RowFinite(feat, r)) rows.push_back(r);
  }
  *complete_rows = static_cast<int64_t>(rows.size());
  *cov = Eigen::MatrixXd::Zero(d, d);
  if (rows.size() < 2) return;
  Eigen::MatrixXd x(rows.size(), d);
  for (size_t i = 0; i < rows.size(); ++i) x.row(i) = feat.row(rows[i]);
  const Eigen::RowVectorXd m = x.colwise().mean();
  x.rowwise() -= m;
  *cov = (x.transpose() * x) / static_cast<double>(rows.size() - 1);
}

void CheckGrayImage(const Eigen::MatrixXd& gray, int block_size) {
  WSNERF_USER_CHECK(gray.rows() >= block_size && gray.cols() >= block_size, "niqe: image ",
                    gray.rows(), "x", gray.cols(), " is smaller than one ", block_size, "x",
                    block_size, " block");
  WSNERF_USER_CHECK(gray.allFinite(), "niqe: image has non-finite values (NaN or Inf)");
  WSNERF_USER_CHECK(gray.maxCoeff() > gray.minCoeff(),
                    "niqe: constant image (every pixel equal): the features are undefined");
}

}  // namespace

void NiqeModel::Check() const {
  WSNERF_USER_CHECK(mu.size() == kNumFeatures, source, ": NIQE mu must have 36 entries, got ",
                    mu.size());
  WSNERF_USER_CHECK(cov.rows() == kNumFeatures && cov.cols() == kNumFeatures, source,
                    ": NIQE cov must be 36x36, got ", cov.rows(), "x", cov.cols());
  WSNERF_USER_CHECK(mu.allFinite() && cov.allFinite(), source, ": NIQE model has non-finite values");
  WSNERF_USER_CHECK((cov - cov.transpose()).cwiseAbs().maxCoeff() <=
                        1e-9 * std::max(1.0, cov.cwiseAbs().maxCoeff()),
                    source, ": NIQE covariance is not symmetric");
}

NiqeModel ReadNiqeModelMat(const std::string& path) {
  NiqeModel model;
  const Eigen::MatrixXd mu = ReadMatMatrix(path, "mu_prisparam");
  WSNERF_FILE_CHECK(mu.size() == kNumFeatures, path, "mu_prisparam must have 36 entries, got ",
                    mu.rows(), "x", mu.cols());
  model.mu = Eigen::Map<const Eigen::VectorXd>(mu.data(), kNumFeatures);
  model.cov = ReadMatMatrix(path, "cov_prisparam");
  model.source = path;
  model.Check();
  return model;
}

NiqeModel ReadNiqeModelJson(const std::string& path) {
  const Json json = ReadJsonFile(path);
  WSNERF_FILE_CHECK(json.is_object() && json.value("format", "") == "wsnerf-niqe-model", path,
                    "not a NIQE model (expected \"format\": \"wsnerf-niqe-model\")");
  WSNERF_FILE_CHECK(json.contains("mu") && json["mu"].is_array() &&
                        json["mu"].size() == kNumFeatures,
                    path, "field 'mu' must be an array of 36 numbers");
  WSNERF_FILE_CHECK(json.contains("cov") && json["cov"].is_array() &&
                        json["cov"].size() == kNumFeatures,
                    path, "field 'cov' must be 36 rows of 36 numbers");
  NiqeModel model;
  model.source = path;
  model.mu.resize(kNumFeatures);
  model.cov.resize(kNumFeatures, kNumFeatures);
  for (int i = 0; i < kNumFeatures; ++i) {
    WSNERF_FILE_CHECK(json["mu"][i].is_number(), path, "mu[", i, "] is not a number");
    model.mu(i) = json["mu"][i].get<double>();
    const Json& row = json["cov"][i];
    WSNERF_FILE_CHECK(row.is_array() && row.size() == kNumFeatures, path, "cov[", i,
                      "] must have 36 numbers");
    for (int j = 0; j < kNumFeatures; ++j) {
      WSNERF_FILE_CHECK(row[j].is_number(), path, "cov[", i, "][", j, "] is not a number");
      model.cov(i, j) = row[j].get<double>();
    }
  }
  model.Check();
  return model;
}

NiqeModel ReadNiqeModel(const std::string& path) {
  const std::string ext = FileExtension(path);
  if (ext == "mat") return ReadNiqeModelMat(path);
  if (ext == "json") return ReadNiqeModelJson(path);
  throw FileError(path, "NIQE model must be a .mat (official release) or .json file");
}

void WriteNiqeModelJson(const std::string& path, const NiqeModel& model, const Json& info) {
  model.Check();
  Json json;
  json["format"] = "wsnerf-niqe-model";
  json["info"] = info;
  json["mu"] = std::vector<double>(model.mu.data(), model.mu.data() + model.mu.size());
  Json cov = Json::array();
  for (int i = 0; i < model.cov.rows(); ++i) {
    std::vector<double> row(model.cov.cols());
    for (int j = 0; j < model.cov.cols(); ++j) row[j] = model.cov(i, j);
    cov.push_back(row);
  }
  json["cov"] = cov;
  WriteJsonFile(path, json);
}

void NiqeOptions::Check() const {
  WSNERF_USER_CHECK(block_size >= 8 && block_size % 2 == 0,
                    "niqe: block_size must be even and at least 8, got ", block_size);
}

void NiqeFitOptions::Check() const {
  WSNERF_USER_CHECK(block_size >= 8 && block_size % 2 == 0,
                    "niqe-fit: block_size must be even and at least 8, got ", block_size);
  WSNERF_USER_CHECK(sharpness_threshold >= 0.0 && sharpness_threshold < 1.0,
                    "niqe-fit: sharpness_threshold must be in [0,1), got ", sharpness_threshold);
}

NiqeGray ParseNiqeGray(const std::string& name) {
  return ParseEnum<NiqeGray>(name, "NIQE gray conversion");
}

Eigen::MatrixXd NiqeGrayImage(const at::Tensor& hwc, NiqeGray gray) {
  WSNERF_USER_CHECK(hwc.defined() && hwc.dim() == 3 && (hwc.size(2) == 3 || hwc.size(2) == 1),
                    "niqe: image must be HxWx3 or HxWx1, got ", hwc.sizes());
  at::Tensor t = hwc.to(at::kCPU, at::kDouble).contiguous();
  WSNERF_USER_CHECK(at::isfinite(t).all().item<bool>(),
                    "niqe: image has non-finite values (NaN or Inf)");
  const int64_t h = t.size(0), w = t.size(1), c = t.size(2);
  const double* p = t.data_ptr<double>();
  Eigen::MatrixXd out(h, w);
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      const double* px = p + (y * w + x) * c;
      if (c == 1) {
        out(y, x) = std::round(255.0 * px[0]);
        continue;
      }
      // The 8-bit values a file would hold.
      const double r = std::round(255.0 * std::clamp(px[0], 0.0, 1.0));
      const double g = std::round(255.0 * std::clamp(px[1], 0.0, 1.0));
      const double b = std::round(255.0 * std::clamp(px[2], 0.0, 1.0));
      if (gray == NiqeGray::kMatlabRgb2Gray) {
        out(y, x) = std::round(0.298936021293776 * r + 0.587043074451121 * g +
                               0.114020904255103 * b);
      } else {
        out(y, x) = std::round(16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0);
      }
    }
  }
  return out;
}

AggdFit EstimateAggd(const double* values, int64_t n) {
  static const AggdTable table;
  double left_sq = 0.0, right_sq = 0.0, abs_sum = 0.0, sq_sum = 0.0;
  int64_t left_n = 0, right_n = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double v = values[i];
    if (v < 0) {
      left_sq += v * v;
      ++left_n;
    } else if (v > 0) {
      right_sq += v * v;
      ++right_n;
    }
    abs_sum += std::abs(v);
    sq_sum += v * v;
  }
  // mean of an empty set is NaN in MATLAB: the fit is undefined and the row is dropped later.
  const double left_std = left_n > 0 ? std::sqrt(left_sq / left_n) : kNan;
  const double right_std = right_n > 0 ? std::sqrt(right_sq / right_n) : kNan;
  const double gamma_hat = left_std / right_std;
  const double mean_abs = abs_sum / static_cast<double>(n);
  const double r_hat = mean_abs * mean_abs / (sq_sum / static_cast<double>(n));
  const double r_hat_norm = (r_hat * (gamma_hat * gamma_hat * gamma_hat + 1.0) * (gamma_hat + 1.0)) /
                            ((gamma_hat * gamma_hat + 1.0) * (gamma_hat * gamma_hat + 1.0));
  if (!std::isfinite(r_hat_norm)) return {kNan, kNan, kNan};
  size_t best = 0;
  double best_diff = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < table.r_gam.size(); ++k) {
    const double d = (table.r_gam[k] - r_hat_norm) * (table.r_gam[k] - r_hat_norm);
    if (d < best_diff) {  // first minimum, as MATLAB's min
      best_diff = d;
      best = k;
    }
  }
  const double alpha = table.gam[best];
  const double factor = std::sqrt(std::tgamma(1.0 / alpha) / std::tgamma(3.0 / alpha));
  return {alpha, left_std * factor, right_std * factor};
}

Eigen::MatrixXd MatlabImresizeBicubic(const Eigen::MatrixXd& image, double scale) {
  WSNERF_USER_CHECK(scale > 0, "imresize: scale must be positive");
  auto cubic = [](double x) {
    const double ax = std::abs(x), ax2 = ax * ax, ax3 = ax2 * ax;
    if (ax <= 1) return 1.5 * ax3 - 2.5 * ax2 + 1.0;
    if (ax <= 2) return -0.5 * ax3 + 2.5 * ax2 - 4.0 * ax + 2.0;
    return 0.0;
  };
  const bool antialias = scale < 1.0;
  const double kernel_width = antialias ? 4.0 / scale : 4.0;
  // contributions() of imresize.m: weights and (symmetrically mirrored) indices per output.
  auto resize_dim = [&](const Eigen::MatrixXd& in, bool along_rows) {
    const int64_t in_len = along_rows ? in.rows() : in.cols();
    const int64_t out_len = static_cast<int64_t>(std::ceil(static_cast<double>(in_len) * scale));
    const int taps = static_cast<int>(std::ceil(kernel_width)) + 2;
    std::vector<std::vector<std::pair<int64_t, double>>> contrib(out_len);
    for (int64_t x = 1; x <= out_len; ++x) {
      const double u = static_cast<double>(x) / scale + 0.5 * (1.0 - 1.0 / scale);
      const double left = std::floor(u - kernel_width / 2.0);
      std::vector<double> w(taps);
      double sum = 0.0;
      for (int p = 0; p < taps; ++p) {
        const double d = u - (left + p);
        w[p] = antialias ? scale * cubic(scale * d) : cubic(d);
        sum += w[p];
      }
      for (int p = 0; p < taps; ++p) {
        if (w[p] == 0.0) continue;  // imresize drops all-zero columns; a zero weight adds nothing
        int64_t idx = static_cast<int64_t>(left) + p;  // 1-based
        const int64_t period = 2 * in_len;
        int64_t m = ((idx - 1) % period + period) % period;  // aux = [1:n, n:-1:1]
        const int64_t src = m < in_len ? m : period - 1 - m;  // 0-based
        contrib[x - 1].push_back({src, w[p] / sum});
      }
    }
    Eigen::MatrixXd out = along_rows ? Eigen::MatrixXd(out_len, in.cols())
                                     : Eigen::MatrixXd(in.rows(), out_len);
    if (along_rows) {
      for (int64_t c = 0; c < in.cols(); ++c) {
        for (int64_t o = 0; o < out_len; ++o) {
          double v = 0.0;
          for (const auto& [src, w] : contrib[o]) v += w * in(src, c);
          out(o, c) = v;
        }
      }
    } else {
      for (int64_t o = 0; o < out_len; ++o) {
        for (int64_t r = 0; r < in.rows(); ++r) {
          double v = 0.0;
          for (const auto& [src, w] : contrib[o]) v += w * in(r, src);
          out(r, o) = v;
        }
      }
    }
    return out;
  };
  // imresize resizes the dimension with the smaller scale first; equal scales: rows first.
  return resize_dim(resize_dim(image, true), false);
}

Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& a) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  const double norm = s.size() > 0 ? s(0) : 0.0;
  // MATLAB pinv: tol = max(size(A)) * eps(norm(A)); eps(x) = 2^(floor(log2 x) - 52).
  const double eps_norm = norm > 0 ? std::ldexp(1.0, std::ilogb(norm) - 52) : 0.0;
  const double tol = static_cast<double>(std::max(a.rows(), a.cols())) * eps_norm;
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(s.size());
  for (int64_t i = 0; i < s.size(); ++i) {
    if (s(i) > tol) inv(i) = 1.0 / s(i);
  }
  return svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
}

Eigen::MatrixXd NiqeFeatures(const Eigen::MatrixXd& gray, int block_size,
                             std::vector<double>* sharpness) {
  CheckGrayImage(gray, block_size);
  const int block_rows = static_cast<int>(gray.rows() / block_size);
  const int block_cols = static_cast<int>(gray.cols() / block_size);
  Eigen::MatrixXd im = gray.topLeftCorner(block_rows * block_size, block_cols * block_size);
  Eigen::MatrixXd feats(block_rows * block_cols, kNumFeatures);
  for (int scale = 1; scale <= 2; ++scale) {
    const cv::Mat mat = ToMat(im);
    cv::Mat structdis, sigma;
    Mscn(mat, &structdis, &sigma);
    const int block = block_size / scale;
    ScaleFeatures(structdis, block, block_rows, block_cols, &feats, (scale - 1) * 18);
    if (scale == 1 && sharpness != nullptr) {
      sharpness->assign(static_cast<size_t>(block_rows) * block_cols, 0.0);
      for (int b = 0; b < block_rows * block_cols; ++b) {
        const int br = b / block_cols, bc = b % block_cols;
        const cv::Mat roi = sigma(cv::Rect(bc * block, br * block, block, block));
        (*sharpness)[b] = cv::mean(roi)[0];
      }
    }
    if (scale == 1) im = MatlabImresizeBicubic(im, 0.5);
  }
  return feats;
}

Eigen::MatrixXd NiqeMscn(const Eigen::MatrixXd& gray) {
  cv::Mat structdis, sigma;
  Mscn(ToMat(gray), &structdis, &sigma);
  Eigen::MatrixXd out;
  cv::cv2eigen(structdis, out);
  return out;
}

double NiqeFromGray(const Eigen::MatrixXd& gray, const NiqeModel& model, int block_size) {
  return NiqeDistance(NiqeFeatures(gray, block_size), model);
}

double NiqeDistance(const Eigen::MatrixXd& feats, const NiqeModel& model) {
  Eigen::VectorXd mu;
  Eigen::MatrixXd cov;
  int64_t complete = 0;
  NanMeanCov(feats, &mu, &cov, &complete);
  WSNERF_USER_CHECK(complete > 0 && mu.allFinite(),
                    "niqe: no block has defined features (flat or degenerate image)");
  const Eigen::VectorXd d = model.mu - mu;
  const Eigen::MatrixXd inv = PseudoInverse((model.cov + cov) / 2.0);
  const double q = d.dot(inv * d);
  return std::sqrt(q);
}

double Niqe(const at::Tensor& hwc, const NiqeModel& model, const NiqeOptions& options) {
  options.Check();
  return NiqeFromGray(NiqeGrayImage(hwc, options.gray), model, options.block_size);
}

NiqeFitResult FitNiqeModel(const std::vector<std::string>& image_paths,
                           const NiqeFitOptions& options) {
  options.Check();
  WSNERF_USER_CHECK(!image_paths.empty(), "niqe-fit: no images given");
  NiqeFitResult result;
  std::vector<Eigen::RowVectorXd> kept;
  for (const std::string& path : image_paths) {
    const Image image = ReadImage(path);
    Eigen::MatrixXd gray;
    std::vector<double> sharpness;
    Eigen::MatrixXd feats;
    try {
      gray = NiqeGrayImage(image.data, options.gray);
      feats = NiqeFeatures(gray, options.block_size, &sharpness);
    } catch (const UserError& e) {
      throw FileError(path, e.what());
    }
    const double max_sharpness = *std::max_element(sharpness.begin(), sharpness.end());
    for (int64_t b = 0; b < feats.rows(); ++b) {
      ++result.patches_total;
      if (sharpness[b] > options.sharpness_threshold * max_sharpness) {
        kept.push_back(feats.row(b));
        ++result.patches_kept;
      }
    }
    ++result.images;
  }
  Eigen::MatrixXd all(static_cast<int64_t>(kept.size()), kNumFeatures);
  for (size_t i = 0; i < kept.size(); ++i) all.row(i) = kept[i];
  int64_t complete = 0;
  NanMeanCov(all, &result.model.mu, &result.model.cov, &complete);
  WSNERF_USER_CHECK(complete >= 2 && result.model.mu.allFinite(),
                    "niqe-fit: fewer than 2 patches with defined features were kept (",
                    complete, "); give more or larger sharp images");
  result.model.source = "niqe-fit";
  // Symmetrise exactly (the product is symmetric up to round-off).
  result.model.cov = (result.model.cov + result.model.cov.transpose()) / 2.0;
  result.model.Check();
  return result;
}

}  // namespace wsnerf
