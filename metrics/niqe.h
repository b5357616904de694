#pragma once
// NIQE (Mittal et al. 2013) with the semantics of the official MATLAB release (utlive/niqe):
// rgb2gray of the 8-bit image with rounding (or the BT.601 Y of YCbCr, rounded, as BasicSR),
// top-left crop to multiples of the block size, MSCN with a 7x7 Gaussian (sigma 7/6, replicate
// border, +1 in the denominator), 18 AGGD features per block at full scale (96x96) and after a
// MATLAB bicubic antialiased imresize(0.5) of the unrounded image (48x48), no patch selection at
// test time, distance sqrt(d pinv((S_p + S_d)/2) d^T). Lower is better.

#include <ATen/ATen.h>
#include <Eigen/Core>

#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/image.h"
#include "core/json_config.h"

namespace wsnerf {

// The pristine multivariate Gaussian: mean (36) and covariance (36x36).
struct NiqeModel {
  Eigen::VectorXd mu;
  Eigen::MatrixXd cov;
  std::string source;  // file it came from, for the record
  void Check() const;  // 36-d, finite, symmetric covariance
};

// Official modelparameters.mat (mu_prisparam 1x36, cov_prisparam 36x36) via libmatio.
NiqeModel ReadNiqeModelMat(const std::string& path);
// Our JSON: {"format":"wsnerf-niqe-model","mu":[36],"cov":[[36]x36], ...}.
NiqeModel ReadNiqeModelJson(const std::string& path);
// By extension: .mat or .json.
NiqeModel ReadNiqeModel(const std::string& path);
void WriteNiqeModelJson(const std::string& path, const NiqeModel& model, const Json& info);

enum class NiqeGray {
  kMatlabRgb2Gray,  // round(0.298936021293776 R + 0.587043074451121 G + 0.114020904255103 B)
  kYcbcrY,          // round(16 + (65.481 R + 128.553 G + 24.966 B) / 255) (BasicSR / MATLAB)
};
WSNERF_ENUM_NAMES(NiqeGray, {{NiqeGray::kMatlabRgb2Gray, "rgb2gray"}, {NiqeGray::kYcbcrY, "ycbcr"}})

struct NiqeOptions {
  NiqeGray gray = NiqeGray::kMatlabRgb2Gray;  // how RGB becomes one 0..255 channel
  int block_size = 96;                        // full-scale block side (half at scale 2); even
  void Check() const;
};

// "rgb2gray" | "ycbcr"
NiqeGray ParseNiqeGray(const std::string& name);

// One 0..255 gray channel (HxW double, rounded) from an HxWx3 [0,1] image: the 8-bit values are
// round(255 x). A 1-channel image is taken as gray directly (x 255, rounded).
Eigen::MatrixXd NiqeGrayImage(const at::Tensor& hwc, NiqeGray gray);

// The 36 x blocks feature matrix (one row per block; scale-1 features first). `sharpness`, when
// given, receives the mean of sigma over each full-scale block (used by niqe-fit).
Eigen::MatrixXd NiqeFeatures(const Eigen::MatrixXd& gray, int block_size,
                             std::vector<double>* sharpness = nullptr);

// The MSCN coefficients (im - mu) / (sigma + 1) of a 0..255 gray image, exactly 0 where im - mu
// is round-off (constant windows). Exposed for tests.
Eigen::MatrixXd NiqeMscn(const Eigen::MatrixXd& gray);

// NIQE of an image (HxWx3 or HxWx1, [0,1]). Throws UserError for images smaller than one block,
// non-finite values, or images whose features are all undefined (e.g. constant images).
double Niqe(const at::Tensor& hwc, const NiqeModel& model, const NiqeOptions& options = {});
double NiqeFromGray(const Eigen::MatrixXd& gray, const NiqeModel& model, int block_size = 96);
// Distance of NIQE feature rows (blocks x 36, NaN rows allowed: the official nanmean/nancov) to
// a pristine model; the rows may pool the blocks of several images (the WS-NeRF reward).
double NiqeDistance(const Eigen::MatrixXd& features, const NiqeModel& model);

// MATLAB imresize(im, scale) with the default bicubic kernel and antialiasing (scale < 1),
// symmetric boundary handling, double precision. Exposed for tests.
Eigen::MatrixXd MatlabImresizeBicubic(const Eigen::MatrixXd& image, double scale);

// AGGD fit of estimateaggdparam.m: alpha, left and right beta. Exposed for tests.
struct AggdFit {
  double alpha, beta_left, beta_right;
};
AggdFit EstimateAggd(const double* values, int64_t n);

// Moore-Penrose pseudo-inverse with MATLAB's default tolerance max(size) * eps(norm(A)).
Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& a);

// Fitting a pristine model from sharp images (estimatemodelparam.m): per image, blocks whose
// sharpness exceeds sharpness_threshold * max are kept; mean and covariance over all kept rows.
struct NiqeFitOptions {
  int block_size = 96;               // block side at full scale
  double sharpness_threshold = 0.75; // the release's sh_th
  NiqeGray gray = NiqeGray::kMatlabRgb2Gray;
  void Check() const;
};
struct NiqeFitResult {
  NiqeModel model;
  int64_t images = 0;
  int64_t patches_total = 0;
  int64_t patches_kept = 0;
};
NiqeFitResult FitNiqeModel(const std::vector<std::string>& image_paths,
                           const NiqeFitOptions& options);

}  // namespace wsnerf
