#include "datasets/realism.h"

#include <gtest/gtest.h>

#include <cmath>

#include "datasets/random_utils.h"

namespace wsnerf {
namespace {

TEST(Realism, MatricesAreTheReferenceConstants) {
  EXPECT_DOUBLE_EQ(kRsblurCcm[1][2], -0.598678);
  EXPECT_DOUBLE_EQ(kRsblurCcm[2][2], 1.642907);
  EXPECT_DOUBLE_EQ(kRsblurLin2Xyz[0][1], 0.212673);
  EXPECT_DOUBLE_EQ(kRsblurXyz2Lin[1][0], -1.537139);
  ColorMatrix inv = InvertColorMatrix(kRsblurCcm);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += kRsblurCcm[i][k] * inv[k][j];
      EXPECT_NEAR(s, i == j ? 1.0 : 0.0, 1e-12);
    }
  }
  // lin2xyz followed by xyz2lin is the identity to the printed precision of the constants.
  std::vector<float> px = {0.2f, 0.5f, 0.7f};
  ApplyColorMatrix(&px, kRsblurLin2Xyz);
  ApplyColorMatrix(&px, kRsblurXyz2Lin);
  EXPECT_NEAR(px[0], 0.2, 1e-4);
  EXPECT_NEAR(px[1], 0.5, 1e-4);
  EXPECT_NEAR(px[2], 0.7, 1e-4);
}

TEST(Realism, FlatPatchNoiseVarianceMatchesTheShotReadModel) {
  const double x = 0.3, shot = 1e-3, read = 2e-5;
  std::vector<float> raw(200000, static_cast<float>(x));
  std::mt19937_64 rng(42);
  AddShotReadNoise(&raw, shot, read, rng);
  double mean = 0, var = 0;
  for (float v : raw) mean += v;
  mean /= raw.size();
  for (float v : raw) var += (v - mean) * (v - mean);
  var /= raw.size() - 1;
  const double expected = shot * x + read;  // Poisson: Var[shot*N] = shot^2 * x/shot
  // Sampling error of a variance estimate: ~sqrt(2/n) = 0.3% relative; allow 3%.
  EXPECT_NEAR(var / expected, 1.0, 0.03);
  EXPECT_NEAR(mean, x, 4 * std::sqrt(expected / raw.size()) + 1e-7);
}

TEST(Realism, NoiseLevelsFollowTheIsoModel) {
  std::mt19937_64 rng(9);
  const int n = 20000;
  double resid = 0, resid2 = 0;
  for (int i = 0; i < n; ++i) {
    double iso, shot, read;
    SampleNoiseLevels(rng, 100, 1600, &iso, &shot, &read);
    ASSERT_GE(iso, 100);
    ASSERT_LT(iso, 1600);
    ASSERT_GT(shot, 0);
    double r = std::log(read) - (2.2282 * std::log(shot) + 0.45982);
    resid += r;
    resid2 += r * r;
  }
  resid /= n;
  double sd = std::sqrt(resid2 / n - resid * resid);
  EXPECT_NEAR(resid, 0.0, 0.01);
  EXPECT_NEAR(sd, 0.25, 0.01);
}

TEST(Realism, MosaicDemosaicOfASmoothImageIsNearlyTheIdentity) {
  const int w = 64, h = 48;
  std::vector<float> rgb(w * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float* p = &rgb[(y * w + x) * 3];
      p[0] = 0.5f + 0.3f * std::sin(x * 0.12f) * std::cos(y * 0.09f);
      p[1] = 0.4f + 0.2f * std::cos(x * 0.07f + y * 0.05f);
      p[2] = 0.3f + 0.25f * std::sin(y * 0.1f);
    }
  }
  std::vector<float> back = DemosaicMalvar(MosaicRggb(rgb, w, h), w, h);
  double max_err = 0, sum_err = 0;
  for (size_t i = 0; i < rgb.size(); ++i) {
    max_err = std::max(max_err, static_cast<double>(std::abs(back[i] - rgb[i])));
    sum_err += std::abs(back[i] - rgb[i]);
  }
  // Malvar's kernels are exact on linear ramps; on this curved signal the second-order error
  // peaks at a few percent near the mirrored borders.
  EXPECT_LT(max_err, 0.05);
  EXPECT_LT(sum_err / rgb.size(), 0.003);
  // A constant image is reconstructed exactly, borders included.
  std::vector<float> flat(w * h * 3, 0.25f);
  std::vector<float> flat_back = DemosaicMalvar(MosaicRggb(flat, w, h), w, h);
  for (float v : flat_back) ASSERT_NEAR(v, 0.25f, 1e-6);
}

TEST(Realism, MosaicIsRggb) {
  std::vector<float> rgb = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};  // 2x2
  std::vector<float> raw = MosaicRggb(rgb, 2, 2);
  EXPECT_EQ(raw, (std::vector<float>{1, 5, 8, 12}));  // R, G / G, B
}

TEST(Realism, WithoutNoiseThePipelineIsGammaOfTheClippedImage) {
  std::vector<float> lin = {0.25f, 0.5f, 0.0f, 0.04f, 0.9f, 0.3f};
  std::mt19937_64 rng(1);
  RealismOptions o;
  o.noise = false;
  RealismRecord rec;
  std::vector<float> out = ApplyRealism(lin, 2, 1, rng, o, &rec);
  for (size_t i = 0; i < lin.size(); ++i) EXPECT_NEAR(out[i], std::pow(lin[i], 1 / 2.2), 1e-6);
  EXPECT_EQ(rec.saturated_pixels, 0);
}

TEST(Realism, SaturatedPixelsAreBrightenedByAlpha) {
  std::vector<float> lin = {1.5f, 0.2f, 0.1f, 0.5f, 0.5f, 0.5f};
  std::mt19937_64 rng(3);
  RealismOptions o;
  o.noise = false;
  o.gamma = 1.0;
  RealismRecord rec;
  std::vector<uint8_t> mask;
  std::vector<float> out = ApplyRealism(lin, 2, 1, rng, o, &rec, &mask);
  EXPECT_EQ(rec.saturated_pixels, 1);
  EXPECT_EQ(mask, (std::vector<uint8_t>{1, 0}));
  EXPECT_GE(rec.alpha, 0.25);
  EXPECT_LE(rec.alpha, 1.75);
  EXPECT_FLOAT_EQ(out[0], 1.0f);
  EXPECT_NEAR(out[1], std::min(1.0, 0.2 + rec.alpha), 1e-6);
  EXPECT_NEAR(out[2], std::min(1.0, 0.1 + rec.alpha), 1e-6);
  EXPECT_FLOAT_EQ(out[3], 0.5f);
}

TEST(Realism, FullPipelineKeepsAMidGreyNearItsValueAndAddsNoise) {
  const int w = 64, h = 64;
  std::vector<float> lin(w * h * 3, 0.2f);
  std::mt19937_64 rng(5);
  RealismOptions o;
  o.iso_min = o.iso_max = 1600;
  RealismRecord rec;
  std::vector<float> out = ApplyRealism(lin, w, h, rng, o, &rec);
  double mean = 0, var = 0;
  for (float v : out) mean += v;
  mean /= out.size();
  for (float v : out) var += (v - mean) * (v - mean);
  var /= out.size();
  EXPECT_NEAR(mean, std::pow(0.2, 1 / 2.2), 0.03);
  EXPECT_GT(var, 1e-5);
  EXPECT_NEAR(rec.iso, 1600, 1e-9);
}

}  // namespace
}  // namespace wsnerf
