#include "engine/field/ray_marching.h"

#include "core/error.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>

namespace wsnerf {
namespace {

void CheckInputs(const at::Tensor& origins, const at::Tensor& directions,
                 const MarchOptions& options, const at::Tensor& jitter,
                 const at::Tensor& occupancy, int res) {
  WSNERF_CHECK(origins.dim() == 2 && origins.size(1) == 3 && origins.scalar_type() == at::kFloat,
               "origins must be float32 [R,3]");
  WSNERF_CHECK(directions.sizes() == origins.sizes() && directions.scalar_type() == at::kFloat,
               "directions must be float32 [R,3]");
  options.Check();
  if (jitter.defined()) {
    WSNERF_CHECK(jitter.dim() == 1 && jitter.size(0) == origins.size(0) &&
                     jitter.scalar_type() == at::kFloat,
                 "jitter must be float32 [R]");
  }
  if (occupancy.defined()) {
    WSNERF_CHECK(res >= 1 && occupancy.dim() == 1 &&
                     occupancy.size(0) == int64_t(res) * res * res &&
                     occupancy.scalar_type() == at::kByte,
                 "occupancy must be uint8 [res^3]");
  }
}

// Everything one sample test needs; the same float operations as the reference below.
struct Marcher {
  const float* o;
  const float* d;
  const float* jitter;
  const uint8_t* occ;
  int res;
  float near, step;
  int num_steps;
  ContractionType type;
  double center[3], half[3];

  inline float T(int64_t r, int i) const {
    const float j = jitter ? jitter[r] : 0.5f;
    return (float(i) + j) * step + near;
  }
  inline bool Keep(int64_t r, float t) const {
    float x[3], u[3];
    for (int k = 0; k < 3; ++k) x[k] = o[3 * r + k] + t * d[3 * r + k];
    ContractPoint(x, type, center, half, u);
    int64_t cell[3];
    for (int k = 0; k < 3; ++k) {
      if (!(u[k] >= 0.0f && u[k] <= 1.0f)) return false;  // also rejects NaN
      cell[k] = std::min<int64_t>(int64_t(u[k] * float(res)), res - 1);
    }
    if (!occ) return true;
    return occ[(cell[0] * res + cell[1]) * res + cell[2]] != 0;
  }
};

}  // namespace

void MarchOptions::Check() const {
  WSNERF_USER_CHECK(std::isfinite(near) && near >= 0, "march: near must be finite and >= 0, got ",
                    near);
  WSNERF_USER_CHECK(std::isfinite(far) && far > near,
                    "march: far must be finite and > near, got far=", far, " near=", near);
  WSNERF_USER_CHECK(max_samples >= 1, "march: max_samples must be >= 1, got ", max_samples);
}

PackedSamples MarchRays(const at::Tensor& origins_in, const at::Tensor& directions_in,
                        const MarchOptions& options, const ContractionOptions& contraction,
                        const at::Tensor& jitter_in, const at::Tensor& occupancy_in,
                        int occupancy_resolution) {
  CheckInputs(origins_in, directions_in, options, jitter_in, occupancy_in, occupancy_resolution);
  if (!origins_in.device().is_cpu()) {
    // Non-CPU devices: the generic-ATen reference (identical samples).
    return MarchRaysReference(origins_in, directions_in, options, contraction, jitter_in,
                              occupancy_in, occupancy_resolution);
  }
  const at::Tensor origins = origins_in.detach().contiguous();
  const at::Tensor directions = directions_in.detach().contiguous();
  const at::Tensor jitter = jitter_in.defined() ? jitter_in.detach().contiguous() : jitter_in;
  const at::Tensor occupancy = occupancy_in.defined() ? occupancy_in.contiguous() : occupancy_in;
  const int64_t num_rays = origins.size(0);
  Marcher m;
  m.o = origins.data_ptr<float>();
  m.d = directions.data_ptr<float>();
  m.jitter = jitter.defined() ? jitter.data_ptr<float>() : nullptr;
  m.occ = occupancy.defined() ? occupancy.data_ptr<uint8_t>() : nullptr;
  m.res = occupancy.defined() ? occupancy_resolution : 1;
  m.near = float(options.near);
  m.step = float((options.far - options.near) / options.max_samples);
  m.num_steps = options.max_samples;
  m.type = contraction.Type();
  for (int k = 0; k < 3; ++k) {
    m.center[k] = contraction.center[k];
    m.half[k] = contraction.half_extent[k];
  }
  // Pass 1: count per ray; pass 2: fill at the scanned offsets. Both deterministic.
  at::Tensor counts = at::zeros({num_rays + 1}, at::kLong);
  int64_t* cnt = counts.data_ptr<int64_t>();
  at::parallel_for(0, num_rays, 64, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      int64_t n = 0;
      for (int i = 0; i < m.num_steps; ++i) n += m.Keep(r, m.T(r, i)) ? 1 : 0;
      cnt[r + 1] = n;
    }
  });
  at::Tensor offsets = at::cumsum(counts, 0);
  const int64_t* off = offsets.data_ptr<int64_t>();
  const int64_t total = off[num_rays];
  PackedSamples out;
  out.ray_offsets = offsets;
  out.ray_indices = at::empty({total}, at::kLong);
  out.t = at::empty({total}, at::kFloat);
  out.dt = at::full({total}, m.step, at::kFloat);
  int64_t* ri = out.ray_indices.data_ptr<int64_t>();
  float* ts = out.t.data_ptr<float>();
  at::parallel_for(0, num_rays, 64, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      int64_t k = off[r];
      if (off[r + 1] == k) continue;
      for (int i = 0; i < m.num_steps; ++i) {
        const float t = m.T(r, i);
        if (m.Keep(r, t)) {
          ri[k] = r;
          ts[k] = t;
          ++k;
        }
      }
    }
  });
  return out;
}

PackedSamples MarchRaysReference(const at::Tensor& origins, const at::Tensor& directions,
                                 const MarchOptions& options,
                                 const ContractionOptions& contraction, const at::Tensor& jitter,
                                 const at::Tensor& occupancy, int occupancy_resolution) {
  CheckInputs(origins, directions, options, jitter, occupancy, occupancy_resolution);
  const int64_t num_rays = origins.size(0);
  const int64_t s = options.max_samples;
  const float step = float((options.far - options.near) / options.max_samples);
  const auto fopts = origins.options().dtype(at::kFloat).requires_grad(false);
  at::Tensor j = jitter.defined() ? jitter.detach() : at::full({num_rays}, 0.5f, fopts);
  at::Tensor t = (at::arange(s, fopts).unsqueeze(0) + j.unsqueeze(1)) * step +
                 float(options.near);  // [R,S]
  at::Tensor x = origins.detach().unsqueeze(1) + t.unsqueeze(2) * directions.detach().unsqueeze(1);
  at::Tensor u = Contract(x.reshape({-1, 3}), contraction);  // [R*S,3]
  at::Tensor keep = ((u >= 0) & (u <= 1)).all(1);
  if (occupancy.defined()) {
    const int64_t res = occupancy_resolution;
    at::Tensor cell = (u * float(res)).to(at::kLong).clamp(0, res - 1);
    at::Tensor flat = (cell.select(1, 0) * res + cell.select(1, 1)) * res + cell.select(1, 2);
    keep = keep & occupancy.index_select(0, flat).to(at::kBool);
  }
  at::Tensor flat_keep = at::nonzero(keep).squeeze(1);
  PackedSamples out;
  out.ray_indices = at::div(flat_keep, s, "floor");
  out.t = t.reshape({-1}).index_select(0, flat_keep);
  out.dt = at::full({flat_keep.size(0)}, step, fopts);
  at::Tensor counts = at::bincount(out.ray_indices, {}, num_rays);
  out.ray_offsets = at::cat({at::zeros({1}, counts.options()), at::cumsum(counts, 0)});
  return out;
}

}  // namespace wsnerf
