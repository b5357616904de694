#include "engine/field/occupancy_grid.h"

#include "core/error.h"
#include "engine/field/field.h"

#include <torch/csrc/autograd/grad_mode.h>

#include <algorithm>
#include <cmath>

namespace wsnerf {

void OccupancyGridOptions::Check() const {
  WSNERF_USER_CHECK(resolution >= 1 && resolution <= 512,
                    "occupancy.resolution must be in [1, 512], got ", resolution);
  WSNERF_USER_CHECK(threshold >= 0 && std::isfinite(threshold),
                    "occupancy.threshold must be >= 0, got ", threshold);
  WSNERF_USER_CHECK(ema_decay >= 0 && ema_decay <= 1, "occupancy.ema_decay must be in [0, 1], got ",
                    ema_decay);
  WSNERF_USER_CHECK(warmup_steps >= 0, "occupancy.warmup_steps must be >= 0, got ", warmup_steps);
  WSNERF_USER_CHECK(update_every >= 1, "occupancy.update_every must be >= 1, got ", update_every);
}

OccupancyGrid::OccupancyGrid(const OccupancyGridOptions& options) : options_(options) {
  options_.Check();
  Reset();
}

void OccupancyGrid::Reset() {
  const int64_t res = options_.resolution;
  values_ = at::zeros({res * res * res}, at::kFloat);
  binary_ = at::ones({res * res * res}, at::kByte);
}

bool OccupancyGrid::UpdateEveryNSteps(RadianceField& field, int64_t step, double step_size) {
  if (step % options_.update_every != 0) return false;
  Update(field, step, step_size);
  return true;
}

void OccupancyGrid::Update(RadianceField& field, int64_t step, double step_size) {
  WSNERF_CHECK(std::isfinite(step_size) && step_size > 0, "step_size must be > 0");
  torch::NoGradGuard no_grad;
  const int64_t res = options_.resolution;
  const int64_t cells = res * res * res;
  at::Tensor indices;
  if (step < options_.warmup_steps) {
    indices = at::arange(cells, at::kLong);
  } else {
    // nerfacc: a random quarter of all cells plus as many of the occupied ones.
    const int64_t quarter = std::max<int64_t>(1, cells / 4);
    at::Tensor uniform = at::randint(cells, {quarter}, at::kLong);
    at::Tensor occupied = at::nonzero(binary_).squeeze(1);
    if (occupied.size(0) > quarter) {
      occupied = occupied.index_select(0, at::randperm(occupied.size(0), at::kLong).slice(0, 0, quarter));
    }
    indices = std::get<0>(at::_unique(at::cat({uniform, occupied}), /*sorted=*/true));
  }
  // Jittered point inside each chosen cell, in unit-cube coordinates.
  at::Tensor ix = at::div(indices, res * res, "floor");
  at::Tensor iy = at::div(indices, res, "floor").remainder(res);
  at::Tensor iz = indices.remainder(res);
  at::Tensor cell = at::stack({ix, iy, iz}, 1).to(at::kFloat);
  at::Tensor unit = ((cell + at::rand({indices.size(0), 3}, at::kFloat)) / float(res))
                        .to(field.GridParameters()[0].device());
  const int64_t chunk = 1 << 16;
  std::vector<at::Tensor> sigmas;
  for (int64_t b = 0; b < unit.size(0); b += chunk) {
    sigmas.push_back(field.QueryDensityUnit(unit.slice(0, b, std::min(b + chunk, unit.size(0)))));
  }
  at::Tensor opacity = at::cat(sigmas).to(at::kCPU) * step_size;
  at::Tensor old = values_.index_select(0, indices);
  values_.index_copy_(0, indices, at::maximum(old * float(options_.ema_decay), opacity));
  RefreshBinary();
}

void OccupancyGrid::RefreshBinary() {
  const double mean = values_.mean().item<double>();
  const double lo = values_.min().item<double>(), hi = values_.max().item<double>();
  // A grid without structure (an untrained field: the same opacity everywhere up to rounding,
  // tables ~1e-4 in float32, adjacent bf16 levels of the raw density, <= 0.4%, on the bf16 path)
  // is no evidence of empty space: keep every cell. Without this the rule below would mark a
  // uniform grid below the threshold empty (or split it at a rounding step), and the field
  // would never receive a sample there. (A grid of zeros is empty space, evidence enough.)
  if (hi > 0 && hi - lo <= 1e-2 * hi) {
    binary_ = at::ones_like(values_, at::kByte);
    return;
  }
  binary_ = (values_ > std::min(mean, options_.threshold)).to(at::kByte);
}

double OccupancyGrid::OccupiedFraction() const {
  return binary_.to(at::kFloat).mean().item<double>();
}

void OccupancyGrid::SetValues(const at::Tensor& values) {
  const int64_t res = options_.resolution;
  WSNERF_USER_CHECK(values.dim() == 1 && values.size(0) == res * res * res,
                    "occupancy grid values must have ", res * res * res, " entries, got ",
                    values.sizes());
  values_ = values.detach().to(at::kFloat).contiguous().clone();
  RefreshBinary();
}

}  // namespace wsnerf
