#include "datasets/realism.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "datasets/random_utils.h"

namespace wsnerf {

const ColorMatrix kRsblurCcm = {{{0.715759, 0.190960, 0.044601},
                                 {0.110241, 0.851585, -0.598678},
                                 {0.124471, -0.042545, 1.642907}}};
const ColorMatrix kRsblurLin2Xyz = {{{0.412456, 0.212673, 0.019334},
                                     {0.357576, 0.715152, 0.119192},
                                     {0.180437, 0.072175, 0.950304}}};
const ColorMatrix kRsblurXyz2Lin = {{{3.240454, -0.969266, 0.055643},
                                     {-1.537139, 1.876011, -0.204026},
                                     {-0.498531, 0.041556, 1.057225}}};

ColorMatrix InvertColorMatrix(const ColorMatrix& m) {
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  WSNERF_CHECK(std::abs(det) > 1e-12, "singular color matrix");
  ColorMatrix inv;
  inv[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
  inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
  inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
  inv[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
  inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
  inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
  inv[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
  inv[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
  inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
  return inv;
}

void RealismOptions::Check() const {
  WSNERF_USER_CHECK(alpha_min >= 0 && alpha_min <= alpha_max, "realism: need 0 <= alpha_min <= alpha_max");
  WSNERF_USER_CHECK(iso_min > 0 && iso_min <= iso_max, "realism: need 0 < iso_min <= iso_max");
  WSNERF_USER_CHECK(gamma > 0, "realism: gamma must be positive");
}

Json RealismRecord::ToJson() const {
  return Json{{"alpha", alpha}, {"saturated_pixels", saturated_pixels},
              {"iso", iso},     {"shot", shot},
              {"read", read}};
}

void SampleNoiseLevels(std::mt19937_64& rng, double iso_min, double iso_max, double* iso,
                       double* shot, double* read) {
  *iso = internal::UniformReal(rng, iso_min, iso_max);
  double s;
  do {
    s = 9.2857e-07 * *iso + 8.1006e-05 + internal::Normal(rng, 0.0, 5e-5);
  } while (s <= 0);
  *shot = s;
  *read = std::exp(2.2282 * std::log(s) + 0.45982 + internal::Normal(rng, 0.0, 0.25));
}

void ApplyColorMatrix(std::vector<float>* rgb, const ColorMatrix& m) {
  for (size_t i = 0; i + 2 < rgb->size(); i += 3) {
    double in[3] = {(*rgb)[i], (*rgb)[i + 1], (*rgb)[i + 2]};
    for (int j = 0; j < 3; ++j) {
      (*rgb)[i + j] = static_cast<float>(in[0] * m[0][j] + in[1] * m[1][j] + in[2] * m[2][j]);
    }
  }
}

void Clip01(std::vector<float>* values) {
  for (float& v : *values) v = std::clamp(v, 0.0f, 1.0f);
}

std::vector<float> MosaicRggb(const std::vector<float>& rgb, int width, int height) {
  WSNERF_CHECK(rgb.size() == static_cast<size_t>(width) * height * 3, "mosaic: size mismatch");
  std::vector<float> raw(static_cast<size_t>(width) * height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      int channel = (y % 2 == 0) ? (x % 2 == 0 ? 0 : 1) : (x % 2 == 0 ? 1 : 2);
      raw[static_cast<size_t>(y) * width + x] = rgb[(static_cast<size_t>(y) * width + x) * 3 + channel];
    }
  }
  return raw;
}

namespace {

int Mirror(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) {
    if (i < 0) i = -i;
    if (i >= n) i = 2 * (n - 1) - i;
  }
  return i;
}

// Malvar-He-Cutler kernels, times 8.
constexpr float kGAtRb[5][5] = {{0, 0, -1, 0, 0}, {0, 0, 2, 0, 0}, {-1, 2, 4, 2, -1},
                                {0, 0, 2, 0, 0},  {0, 0, -1, 0, 0}};
// Colour at a green pixel whose row holds that colour (horizontal neighbours).
constexpr float kRowNeighbours[5][5] = {{0, 0, 0.5f, 0, 0}, {0, -1, 0, -1, 0}, {-1, 4, 5, 4, -1},
                                        {0, -1, 0, -1, 0},  {0, 0, 0.5f, 0, 0}};
// Colour at a green pixel whose column holds that colour (vertical neighbours).
constexpr float kColNeighbours[5][5] = {{0, 0, -1, 0, 0}, {0, -1, 4, -1, 0}, {0.5f, 0, 5, 0, 0.5f},
                                        {0, -1, 4, -1, 0}, {0, 0, -1, 0, 0}};
// Red at blue / blue at red (diagonal neighbours).
constexpr float kDiagonal[5][5] = {{0, 0, -1.5f, 0, 0}, {0, 2, 0, 2, 0}, {-1.5f, 0, 6, 0, -1.5f},
                                   {0, 2, 0, 2, 0},     {0, 0, -1.5f, 0, 0}};

}  // namespace

std::vector<float> DemosaicMalvar(const std::vector<float>& raw, int width, int height) {
  WSNERF_CHECK(raw.size() == static_cast<size_t>(width) * height, "demosaic: size mismatch");
  std::vector<float> rgb(static_cast<size_t>(width) * height * 3);
  auto at = [&](int y, int x) {
    return raw[static_cast<size_t>(Mirror(y, height)) * width + Mirror(x, width)];
  };
  auto conv = [&](const float (&k)[5][5], int y, int x) {
    float s = 0;
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        float w = k[dy + 2][dx + 2];
        if (w != 0) s += w * at(y + dy, x + dx);
      }
    }
    return s * 0.125f;
  };
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      float* px = &rgb[(static_cast<size_t>(y) * width + x) * 3];
      float v = at(y, x);
      bool even_row = y % 2 == 0, even_col = x % 2 == 0;
      if (even_row && even_col) {  // R
        px[0] = v;
        px[1] = conv(kGAtRb, y, x);
        px[2] = conv(kDiagonal, y, x);
      } else if (!even_row && !even_col) {  // B
        px[2] = v;
        px[1] = conv(kGAtRb, y, x);
        px[0] = conv(kDiagonal, y, x);
      } else if (even_row) {  // G in a red row: red left/right, blue above/below
        px[1] = v;
        px[0] = conv(kRowNeighbours, y, x);
        px[2] = conv(kColNeighbours, y, x);
      } else {  // G in a blue row: blue left/right, red above/below
        px[1] = v;
        px[2] = conv(kRowNeighbours, y, x);
        px[0] = conv(kColNeighbours, y, x);
      }
    }
  }
  return rgb;
}

void AddShotReadNoise(std::vector<float>* raw, double shot, double read, std::mt19937_64& rng) {
  WSNERF_CHECK(shot > 0 && read >= 0, "noise: shot must be > 0 and read >= 0");
  const double read_std = std::sqrt(read);
  for (float& v : *raw) {
    double lambda = std::max(0.0, static_cast<double>(v)) / shot;
    double count = 0;
    if (lambda > 0) {
      std::poisson_distribution<int64_t> poisson(lambda);
      count = static_cast<double>(poisson(rng));
    }
    v = static_cast<float>(count * shot + internal::Normal(rng, 0.0, read_std));
  }
}

void GammaEncode(std::vector<float>* values, double gamma) {
  const double e = 1.0 / gamma;
  for (float& v : *values) v = static_cast<float>(std::pow(std::clamp(v, 0.0f, 1.0f), e));
}

std::vector<float> ApplyRealism(const std::vector<float>& linear, int width, int height,
                                std::mt19937_64& rng, const RealismOptions& options,
                                RealismRecord* record, std::vector<uint8_t>* saturation_mask) {
  options.Check();
  const size_t n = static_cast<size_t>(width) * height;
  WSNERF_CHECK(linear.size() == n * 3, "realism: size mismatch");
  RealismRecord rec;
  std::vector<float> lq = linear;
  // 1. Saturation: where the linear image exceeds 1 before clipping.
  std::vector<uint8_t> sat(n, 0);
  for (size_t i = 0; i < n; ++i) {
    sat[i] = (lq[i * 3] > 1.0f || lq[i * 3 + 1] > 1.0f || lq[i * 3 + 2] > 1.0f) ? 1 : 0;
    rec.saturated_pixels += sat[i];
  }
  rec.alpha = internal::UniformReal(rng, options.alpha_min, options.alpha_max);
  Clip01(&lq);
  if (options.saturation) {
    for (size_t i = 0; i < n; ++i) {
      if (!sat[i]) continue;
      for (int c = 0; c < 3; ++c) {
        lq[i * 3 + c] = std::clamp(lq[i * 3 + c] + static_cast<float>(rec.alpha), 0.0f, 1.0f);
      }
    }
  }
  if (options.noise) {
    // 2. Noise levels.
    SampleNoiseLevels(rng, options.iso_min, options.iso_max, &rec.iso, &rec.shot, &rec.read);
    // 3. linear sRGB -> XYZ -> camera RGB.
    ApplyColorMatrix(&lq, kRsblurLin2Xyz);
    ApplyColorMatrix(&lq, InvertColorMatrix(kRsblurCcm));
    Clip01(&lq);
    // 4. Mosaic; 5. shot + read noise; 6. demosaic and clip.
    std::vector<float> raw = MosaicRggb(lq, width, height);
    AddShotReadNoise(&raw, rec.shot, rec.read, rng);
    lq = DemosaicMalvar(raw, width, height);
    Clip01(&lq);
    // 7. camera RGB -> XYZ -> linear sRGB.
    ApplyColorMatrix(&lq, kRsblurCcm);
    ApplyColorMatrix(&lq, kRsblurXyz2Lin);
    Clip01(&lq);
  }
  // 8. Gamma.
  GammaEncode(&lq, options.gamma);
  if (record) *record = rec;
  if (saturation_mask) *saturation_mask = std::move(sat);
  return lq;
}

}  // namespace wsnerf
