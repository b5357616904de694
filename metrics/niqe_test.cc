#include "metrics/niqe.h"

#include <Eigen/LU>
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

// Inverse of the standard normal CDF by bisection (test helper).
double NormalQuantile(double p) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(NiqeMscn, ConstantAndSymmetricWindowsAreExactlyZero) {
  // Left half a textured pattern, right half constant 249 (TID2013 I06 has 1096 such pixels; the
  // separable filter left +1e-14 on every one of them before, counted on the AGGD's right side).
  Eigen::MatrixXd im(24, 40);
  for (int r = 0; r < 24; ++r) {
    for (int c = 0; c < 40; ++c) im(r, c) = c < 20 ? (r * 7 + c * 13) % 37 + 100 : 249;
  }
  // A horizontal linear ramp in rows 0..11 of columns 8..16: its Gaussian mean equals the centre.
  for (int r = 0; r < 12; ++r) {
    for (int c = 8; c <= 16; ++c) im(r, c) = 60 + c;
  }
  const Eigen::MatrixXd mscn = NiqeMscn(im);
  for (int r = 0; r < 24; ++r) {
    for (int c = 23; c < 40; ++c) EXPECT_EQ(mscn(r, c), 0.0) << r << "," << c;  // window flat
  }
  for (int r = 0; r < 9; ++r) EXPECT_EQ(mscn(r, 12), 0.0) << r;  // window spans only the ramp
  EXPECT_NE(mscn(18, 5), 0.0);   // textured
  EXPECT_LT(mscn(10, 19), 0.0);  // 121 beside three columns of 249: under its local mean
}

TEST(Aggd, GaussianSampleGivesShapeTwo) {
  const int n = 20001;
  std::vector<double> v(n);
  const double sigma = 1.7;
  for (int i = 0; i < n; ++i) v[i] = sigma * NormalQuantile((i + 0.5) / n);
  const AggdFit fit = EstimateAggd(v.data(), n);
  EXPECT_NEAR(fit.alpha, 2.0, 0.01);
  // beta = std * sqrt(Gamma(1/2) / Gamma(3/2)) = std * sqrt(2).
  EXPECT_NEAR(fit.beta_left, sigma * std::sqrt(2.0), 0.02);
  EXPECT_NEAR(fit.beta_right, sigma * std::sqrt(2.0), 0.02);
}

TEST(Aggd, AsymmetricLaplacianGivesShapeOneAndTheBetas) {
  // AGGD with alpha = 1, beta_l = 1, beta_r = 2: the left side holds beta_l / (beta_l + beta_r)
  // of the mass; each side is an exponential of scale beta.
  const int n_left = 10000, n_right = 20000;
  std::vector<double> v;
  for (int i = 0; i < n_left; ++i) v.push_back(std::log((i + 0.5) / n_left));
  for (int i = 0; i < n_right; ++i) v.push_back(-2.0 * std::log((i + 0.5) / n_right));
  const AggdFit fit = EstimateAggd(v.data(), static_cast<int64_t>(v.size()));
  EXPECT_NEAR(fit.alpha, 1.0, 0.01);
  EXPECT_NEAR(fit.beta_left, 1.0, 0.02);
  EXPECT_NEAR(fit.beta_right, 2.0, 0.04);
}

TEST(Aggd, OneSidedDataIsUndefined) {
  std::vector<double> v = {1, 2, 3, 4};
  EXPECT_TRUE(std::isnan(EstimateAggd(v.data(), 4).alpha));
}

TEST(MatlabImresize, OutputSizeAndConstants) {
  const Eigen::MatrixXd c = Eigen::MatrixXd::Constant(7, 10, 3.25);
  const Eigen::MatrixXd r = MatlabImresizeBicubic(c, 0.5);
  ASSERT_EQ(r.rows(), 4);  // ceil(7 / 2)
  ASSERT_EQ(r.cols(), 5);
  EXPECT_NEAR((r.array() - 3.25).abs().maxCoeff(), 0.0, 1e-12);
}

TEST(MatlabImresize, InteriorOfARampIsExact) {
  // Symmetric, normalised kernel centred at u = 2x - 0.5: a linear ramp maps to 2x - 0.5 where
  // the 8-tap support stays inside the image (no mirroring).
  Eigen::MatrixXd ramp(4, 32);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 32; ++c) ramp(r, c) = c + 1;  // MATLAB 1-based values
  const Eigen::MatrixXd out = MatlabImresizeBicubic(ramp, 0.5);
  for (int x = 3; x <= 14; ++x) EXPECT_NEAR(out(0, x - 1), 2.0 * x - 0.5, 1e-12) << x;
  // Symmetric boundary handling: resizing the mirrored ramp gives the mirrored result.
  const Eigen::MatrixXd flipped = MatlabImresizeBicubic(ramp.rowwise().reverse().eval(), 0.5);
  EXPECT_NEAR((flipped.rowwise().reverse() - out).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

TEST(PseudoInverse, InvertibleAndRankDeficient) {
  Eigen::MatrixXd a(2, 2);
  a << 2, 1, 1, 3;
  EXPECT_NEAR((PseudoInverse(a) - a.inverse()).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  Eigen::MatrixXd s = Eigen::MatrixXd::Ones(2, 2);
  EXPECT_NEAR((PseudoInverse(s).array() - 0.25).abs().maxCoeff(), 0.0, 1e-12);
}

TEST(NiqeGray, Conversions) {
  at::Tensor px = at::zeros({1, 1, 3}, at::kFloat);
  px[0][0][0] = 1.0f;  // pure red
  EXPECT_EQ(NiqeGrayImage(px, NiqeGray::kMatlabRgb2Gray)(0, 0), 76.0);  // round(76.229)
  EXPECT_EQ(NiqeGrayImage(px, NiqeGray::kYcbcrY)(0, 0), 81.0);          // round(16 + 65.481)
  at::Tensor white = at::ones({1, 1, 3}, at::kFloat);
  EXPECT_EQ(NiqeGrayImage(white, NiqeGray::kMatlabRgb2Gray)(0, 0), 255.0);
  EXPECT_EQ(NiqeGrayImage(white, NiqeGray::kYcbcrY)(0, 0), 235.0);
}

TEST(NiqeModel, OfficialMatFileLoads) {
  const NiqeModel m = ReadNiqeModel(testing::SharedData("niqe/modelparameters.mat"));
  ASSERT_EQ(m.mu.size(), 36);
  EXPECT_NEAR(m.mu(0), 2.6013136801541448, 1e-15);
  EXPECT_NEAR(m.mu(5), 0.20603212080139155, 1e-15);
  EXPECT_NEAR(m.cov.trace(), 1.6309188316421013, 1e-12);
  EXPECT_NEAR(m.cov.sum(), 13.276807347444823, 1e-10);
}

TEST(NiqeModel, JsonRoundTripAndErrors) {
  const NiqeModel m = ReadNiqeModel(testing::SharedData("niqe/modelparameters.mat"));
  const std::string dir = testing::MakeTempDir("niqe_model");
  WriteNiqeModelJson(dir + "/m.json", m, {{"from", "test"}});
  const NiqeModel back = ReadNiqeModel(dir + "/m.json");
  EXPECT_EQ((back.mu - m.mu).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((back.cov - m.cov).cwiseAbs().maxCoeff(), 0.0);
  WriteJsonFile(dir + "/bad.json", Json{{"format", "wsnerf-niqe-model"}, {"mu", {1, 2}}});
  EXPECT_THROW(ReadNiqeModel(dir + "/bad.json"), UserError);
  EXPECT_THROW(ReadNiqeModel(dir + "/m.txt"), UserError);
}

TEST(Niqe, RejectsTooSmallConstantAndNan) {
  const NiqeModel m = ReadNiqeModel(testing::SharedData("niqe/modelparameters.mat"));
  EXPECT_THROW(Niqe(at::rand({95, 200, 3}), m), UserError);
  EXPECT_THROW(Niqe(at::full({100, 100, 3}, 0.5), m), UserError);
  at::Tensor n = at::rand({100, 100, 3});
  n[10][10][1] = std::nan("");
  EXPECT_THROW(Niqe(n, m), UserError);
}

TEST(Niqe, NoiseIsWorseThanSmoothStructure) {
  const NiqeModel m = ReadNiqeModel(testing::SharedData("niqe/modelparameters.mat"));
  at::manual_seed(5);
  // A smooth pattern with a little texture vs the same pattern buried in strong noise.
  const at::Tensor yy = at::arange(192, at::kDouble).view({192, 1}).expand({192, 192});
  const at::Tensor xx = at::arange(192, at::kDouble).view({1, 192}).expand({192, 192});
  const at::Tensor base = (0.5 + 0.3 * at::sin(xx / 9.0) * at::cos(yy / 13.0)).unsqueeze(2).repeat({1, 1, 3});
  const at::Tensor textured = (base + 0.02 * at::randn({192, 192, 3}, at::kDouble)).clamp(0, 1);
  const at::Tensor noisy = (base + 0.25 * at::randn({192, 192, 3}, at::kDouble)).clamp(0, 1);
  const double q_textured = Niqe(textured, m);
  const double q_noisy = Niqe(noisy, m);
  EXPECT_TRUE(std::isfinite(q_textured));
  EXPECT_GT(q_noisy, q_textured);
}

}  // namespace
}  // namespace wsnerf
