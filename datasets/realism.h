#pragma once
// The RSBlur realism pipeline (Rim et al. 2022, as used by DeepDeblurRF), SPEC 3.2 steps 1-8,
// with the exact constants and matrices of the reference. Images are HxWx3 row-major float
// vectors (linear RGB); the raw mosaic is HxW. Matrices use the row-vector convention of the
// reference: out = in @ M, i.e. out_j = sum_i in_i * M[i][j].
//
// Demosaicing is our own implementation of Malvar, He and Cutler (2004) 5x5 kernels (the CBDNet
// port the reference uses), with mirror (reflect-101) borders, which preserve the Bayer phase.

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

using ColorMatrix = std::array<std::array<double, 3>, 3>;
extern const ColorMatrix kRsblurCcm;       // colorCorrectionMatrix of CCM_matrix.mat
extern const ColorMatrix kRsblurLin2Xyz;   // M_lin2xyz (transpose of the sRGB->XYZ matrix)
extern const ColorMatrix kRsblurXyz2Lin;   // M_xyz2lin
ColorMatrix InvertColorMatrix(const ColorMatrix& m);

struct RealismOptions {
  bool saturation = true;       // step 1
  double alpha_min = 0.25, alpha_max = 1.75;
  bool noise = true;            // steps 2-7 (off: only saturation, clip and gamma)
  double iso_min = 100, iso_max = 1600;
  double gamma = 2.2;           // step 8: x^(1/gamma)
  void Check() const;
};

struct RealismRecord {
  double alpha = 0;       // saturation strength
  int64_t saturated_pixels = 0;
  double iso = 0, shot = 0, read = 0;  // read is a variance
  Json ToJson() const;
};

// Steps 2's noise model: ISO ~ U(iso_min, iso_max); shot = 9.2857e-07*ISO + 8.1006e-05 +
// N(0, 5e-5) resampled until > 0; read = exp(2.2282*log(shot) + 0.45982 + N(0, 0.25)).
void SampleNoiseLevels(std::mt19937_64& rng, double iso_min, double iso_max, double* iso,
                       double* shot, double* read);

// Full pipeline on a linear image (values may exceed 1; the saturation mask is where any
// channel exceeds 1). Returns the gamma-encoded [0,1] image.
std::vector<float> ApplyRealism(const std::vector<float>& linear, int width, int height,
                                std::mt19937_64& rng, const RealismOptions& options,
                                RealismRecord* record, std::vector<uint8_t>* saturation_mask = nullptr);

// Building blocks (tested on their own).
void ApplyColorMatrix(std::vector<float>* rgb, const ColorMatrix& m);
void Clip01(std::vector<float>* values);
std::vector<float> MosaicRggb(const std::vector<float>& rgb, int width, int height);
std::vector<float> DemosaicMalvar(const std::vector<float>& raw, int width, int height);
// raw = poisson(raw/shot)*shot + N(0, sqrt(read)).
void AddShotReadNoise(std::vector<float>* raw, double shot, double read, std::mt19937_64& rng);
void GammaEncode(std::vector<float>* values, double gamma);

}  // namespace wsnerf
