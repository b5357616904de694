// Reference values: ../shared/data/iqa_calibration/ssim_psnr_variants.csv (skimage 0.19.3 / numpy
// on the five TID2013 pairs), NIQE of the official MATLAB code, and the ARNIQA fixture's scores
// computed with PyTorch by tools/make_arniqa_fixture.py.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "core/image_io.h"
#include "core/testing.h"
#include "metrics/arniqa.h"
#include "metrics/gray_ssim_reference_test.h"
#include "metrics/niqe.h"
#include "metrics/psnr.h"
#include "metrics/ssim.h"

namespace wsnerf {
namespace {

const std::vector<std::string> kImages = {"I03", "I04", "I06", "I08", "I19"};

std::map<std::string, std::map<std::string, double>> ReadVariantsCsv() {
  std::ifstream in(testing::SharedData("iqa_calibration/ssim_psnr_variants.csv"));
  EXPECT_TRUE(in.good()) << "missing ssim_psnr_variants.csv";
  std::map<std::string, std::map<std::string, double>> table;
  std::string line;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (header.empty()) {
      header = cells;
      continue;
    }
    for (size_t i = 1; i < cells.size() && i < header.size(); ++i) {
      table[cells[0]][header[i].substr(0, header[i].find('.'))] = std::stod(cells[i]);
    }
  }
  return table;
}

struct Pair {
  at::Tensor dist, ref;
};

const std::map<std::string, Pair>& Pairs() {
  static const std::map<std::string, Pair> pairs = [] {
    std::map<std::string, Pair> p;
    for (const std::string& name : kImages) {
      p[name] = {ReadImage(testing::SharedData("iqa_calibration/dist/" + name + ".bmp")).data,
                 ReadImage(testing::SharedData("iqa_calibration/ref/" + name + ".bmp")).data};
    }
    return p;
  }();
  return pairs;
}

SsimParams Uniform7() {
  SsimParams p;
  p.window = SsimParams::Window::kUniform;
  p.window_size = 7;
  p.sample_covariance = true;
  return p;
}

// CSV row -> how we compute it. The rows are per (dist, ref) image; skimage's first argument is
// the distorted image (image order does not change SSIM; PSNR is symmetric).
struct Variant {
  std::string row;
  std::function<double(const at::Tensor&, const at::Tensor&)> compute;
  double atol;
};

std::vector<Variant> Variants() {
  std::vector<Variant> v;
  auto ssim = [](SsimParams p) {
    return [p](const at::Tensor& a, const at::Tensor& b) { return Ssim(a, b, p); };
  };
  v.push_back({"deblurnerf_ssim", ssim(SsimParamsFor(SsimConvention::kDeblurNerf)), 1e-5});
  v.push_back({"sk_gauss_wang_dr1", ssim(SsimParamsFor(SsimConvention::kGauss)), 1e-5});
  v.push_back({"gauss11_valid_rgb", ssim(SsimParamsFor(SsimConvention::kGauss)), 1e-5});
  v.push_back({"sk_uniform7_dr1", ssim(Uniform7()), 1e-5});
  SsimParams ddrf = Uniform7();  // DeepDeblurRF: [-1,1] data with data_range 1
  ddrf.value_scale = 2.0;
  ddrf.value_offset = -1.0;
  v.push_back({"deepdeblurrf_ssim", ssim(ddrf), 1e-5});
  SsimParams tm;
  tm.border = SsimParams::Border::kReflectSame;
  v.push_back({"tm>=1.5_reflect_same", ssim(tm), 1e-5});
  SsimParams zero;
  zero.border = SsimParams::Border::kZeroSame;
  v.push_back({"pytorch_ssim_zero_same", ssim(zero), 1e-5});
  SsimParams pyiqa_c;  // pyiqa ssimc: RGB x255 rounded, L = 255, ReLU on the cs map
  pyiqa_c.value_scale = 255.0;
  pyiqa_c.round_values = true;
  pyiqa_c.data_range = 255.0;
  pyiqa_c.relu_cs = true;
  v.push_back({"pyiqa_ssimc", ssim(pyiqa_c), 1e-5});
  auto psnr = [](const at::Tensor& a, const at::Tensor& b) { return Psnr(a, b); };
  v.push_back({"sk_psnr_dr1", psnr, 1e-4});
  v.push_back({"deblurnerf_psnr", psnr, 1e-4});
  v.push_back({"3dgs_psnr_meanch",
               [](const at::Tensor& a, const at::Tensor& b) { return PsnrChannelMean(a, b); },
               1e-4});
  return v;
}

TEST(Calibration, SsimAndPsnrVariantsMatchTheReferenceTable) {
  const auto table = ReadVariantsCsv();
  for (const Variant& variant : Variants()) {
    ASSERT_TRUE(table.count(variant.row)) << "row " << variant.row << " not in the CSV";
    for (const std::string& name : kImages) {
      const Pair& p = Pairs().at(name);
      const double got = variant.compute(p.dist, p.ref);
      const double want = table.at(variant.row).at(name);
      EXPECT_NEAR(got, want, variant.atol) << variant.row << " " << name;
      std::printf("{\"calibration\":\"%s\",\"image\":\"%s\",\"ours\":%.7f,\"reference\":%.6f}\n",
                  variant.row.c_str(), name.c_str(), got, want);
    }
  }
}

// The CSV's pyiqa_ssim_Y row (pyiqa `ssim`: Y of YIQ, ReLU on the cs map) checks the direct
// reference of gray_ssim_reference_test.h, which then checks ssim_matlab on the same pairs: the
// two differ only in the gray weights and the ReLU, so ssim_matlab gets an independent check
// on real images.
TEST(Calibration, DirectGraySsimReferenceMatchesPyiqaSsimY) {
  const auto table = ReadVariantsCsv();
  ASSERT_TRUE(table.count("pyiqa_ssim_Y")) << "row pyiqa_ssim_Y not in the CSV";
  for (const std::string& name : kImages) {
    const Pair& p = Pairs().at(name);
    const double got = testing::ReferenceGraySsim(p.dist, p.ref, testing::PyiqaSsimY());
    const double want = table.at("pyiqa_ssim_Y").at(name);
    // Measured: |ours - CSV| <= 2.1e-6 (I03; the others <= 5e-7, the CSV's 6-decimal rounding).
    // ssim_matlab (MATLAB weights, no ReLU) is 3.9e-4 away on I03; dropping the ReLU alone fails
    // I03, I08 and I19; YIQ weights in ssim_matlab's place move I03 by 1.5e-5.
    EXPECT_NEAR(got, want, 5e-6) << name;
    std::printf("{\"calibration\":\"pyiqa_ssim_Y\",\"image\":\"%s\",\"ours\":%.7f,"
                "\"reference\":%.6f}\n", name.c_str(), got, want);
  }
}

TEST(Calibration, SsimMatlabMatchesTheDirectReferenceOnTheTid2013Pairs) {
  for (const std::string& name : kImages) {
    const Pair& p = Pairs().at(name);
    const double want = testing::ReferenceGraySsim(p.dist, p.ref, testing::MatlabSsimIndex());
    const double got = Ssim(p.dist, p.ref, SsimConvention::kMatlab);
    EXPECT_NEAR(got, want, 1e-10) << name;  // measured: |diff| <= 5.2e-14 (I19), round-off
    std::printf("{\"calibration\":\"ssim_matlab\",\"image\":\"%s\",\"ours\":%.10f,"
                "\"reference\":%.10f,\"diff\":%.2g}\n", name.c_str(), got, want, got - want);
  }
}

NiqeModel OfficialModel() { return ReadNiqeModel(testing::SharedData("niqe/modelparameters.mat")); }

// The official MATLAB release's NIQE (computequality.m, rgb2gray) of the five TID2013 images, as
// published in chaofengc/IQA-PyTorch ResultsCalibra/results_official.csv (row "niqe").
// Measured relative errors (MSCN exactly 0 where it is round-off): I04 4.9e-13, I03 -4.87e-4,
// I06 -3.55e-4, I08 +5.65e-3, I19 +3.51e-3. The bounds are about 1.4x those. I03, I06, I08
// and I19 hold 3251, 1249, 4056 and 55654 pixels whose MSCN value is round-off (constant 7x7
// windows); MATLAB leaves a value there whose sign depends on its filter's summation order, so
// no exact match is expected on them. Before (a separable filter's round-off kept) the errors
// were +2.4e-3, +3.5e-4, +9.7e-3, +5.0e-2: I03, I08 and I19 fail these bounds.
TEST(Calibration, NiqeOfficialMatlabOnTid2013) {
  struct Case {
    const char* image;
    double official, rel_tol;
  };
  const Case cases[] = {{"I04", 3.65492152353770, 1e-9},
                        {"I03", 15.7536293917814, 7e-4},
                        {"I06", 3.23547743716998, 5e-4},
                        {"I08", 3.18403333858339, 8e-3},
                        {"I19", 8.63519663862637, 5e-3}};
  for (const Case& c : cases) {
    const std::string path = testing::SharedData(std::string("iqa_calibration/dist/") + c.image + ".bmp");
    const double q = Niqe(ReadImage(path).data, OfficialModel());
    std::printf("{\"calibration\":\"niqe_%s\",\"ours\":%.12f,\"reference\":%.14f,\"rel\":%.3e}\n",
                c.image, q, c.official, q / c.official - 1.0);
    EXPECT_NEAR(q, c.official, c.rel_tol * c.official) << c.image;
  }
}

TEST(Calibration, NiqeBaboonYcbcr) {
  const at::Tensor img = ReadImage(testing::SharedData("iqa_calibration/baboon.png")).data;
  NiqeOptions o;
  o.gray = NiqeGray::kYcbcrY;
  const double q = Niqe(img, OfficialModel(), o);
  std::printf("{\"calibration\":\"niqe_baboon_y\",\"ours\":%.10f,\"reference\":5.72957338}\n", q);
  // The reference is BasicSR's quoted MATLAB R2021a value (notes/metrics.md 3), given to 8
  // digits. Measured: 5.7295738841, 5.0e-7 above it (9e-8 relative). With the round-off MSCN
  // values of its constant windows kept (before issue 14 item 7) it was 5.7297110765, 1.4e-4
  // above: this bound (2x the measured error) fails that, and would fail a model covariance
  // scaled by 1.00001 (1.001 was measured to move NIQE by 1.9e-3 here).
  EXPECT_NEAR(q, 5.72957338, 1e-6);
}

TEST(Calibration, NiqeFitOnReferencesRanksDistortedWorse) {
  std::vector<std::string> refs;
  for (const std::string& name : kImages) {
    refs.push_back(testing::SharedData("iqa_calibration/ref/" + name + ".bmp"));
  }
  const NiqeFitResult fit = FitNiqeModel(refs, NiqeFitOptions{});
  EXPECT_EQ(fit.images, 5);
  EXPECT_EQ(fit.patches_total, 5 * 20);  // 384x512 -> 4 x 5 blocks of 96
  EXPECT_GT(fit.patches_kept, 0);
  EXPECT_LT(fit.patches_kept, fit.patches_total);
  double sum_ref = 0, sum_dist = 0;
  for (const std::string& name : kImages) {
    const Pair& p = Pairs().at(name);
    const double qr = Niqe(p.ref, fit.model), qd = Niqe(p.dist, fit.model);
    std::printf("{\"niqe_fit\":\"%s\",\"ref\":%.6f,\"dist\":%.6f}\n", name.c_str(), qr, qd);
    EXPECT_TRUE(std::isfinite(qr) && std::isfinite(qd));
    EXPECT_GT(qd, qr) << name;
    sum_ref += qr;
    sum_dist += qd;
  }
  EXPECT_GT(sum_dist, sum_ref);
}

TEST(Calibration, ArniqaFixtureMatchesPyTorch) {
  const std::string dir = std::string(WSNERF_SOURCE_DIR) + "/metrics/testdata/";
  const Json expected = ReadJsonFile(dir + "arniqa_fixture_expected.json");
  for (const std::string method : {"bilinear", "bicubic"}) {
    ArniqaOptions o;
    o.downscale = ParseArniqaDownscale(method);
    const Arniqa a = Arniqa::FromFiles(dir + "arniqa_fixture.onnx",
                                       dir + "arniqa_fixture.regressor.json", o);
    for (const auto& [name, entry] : expected["images"].items()) {
      const std::string path = name.rfind("iqa_calibration/", 0) == 0 ? testing::SharedData(name)
                                                                       : dir + name;
      const at::Tensor img = ReadImage(path).data;
      ASSERT_EQ(img.size(0), entry["height"].get<int64_t>());
      const std::vector<float> f = a.EncoderFeature(img);
      const std::vector<double> want_f = entry["feature_full"].get<std::vector<double>>();
      ASSERT_EQ(f.size(), want_f.size());
      for (size_t i = 0; i < f.size(); ++i) {
        EXPECT_NEAR(f[i], want_f[i], 1e-4 * std::max(1.0, std::abs(want_f[i]))) << name << " " << i;
      }
      const double raw = a.RawScore(img), score = a.Score(img);
      const double want_raw = entry[method]["raw"].get<double>();
      const double want = entry[method]["score"].get<double>();
      std::printf("{\"calibration\":\"arniqa_fixture_%s\",\"image\":\"%s\",\"ours\":%.8f,"
                  "\"reference\":%.8f}\n", method.c_str(), name.c_str(), score, want);
      EXPECT_NEAR(raw, want_raw, 1e-3) << name << " " << method;
      EXPECT_NEAR(score, want, 1e-5) << name << " " << method;
    }
  }
}

}  // namespace
}  // namespace wsnerf
