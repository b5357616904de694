#include "engine/field/renderer.h"

#include "core/error.h"
#include "engine/field/compositing.h"
#include "engine/field/ray_marching.h"

#include <torch/csrc/autograd/grad_mode.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace wsnerf {

void RenderOptions::Check() const {
  WSNERF_USER_CHECK(std::isfinite(near) && near >= 0, "render.near must be >= 0, got ", near);
  WSNERF_USER_CHECK(std::isfinite(far) && far > near, "render.far must be > near, got far=", far,
                    " near=", near);
  WSNERF_USER_CHECK(max_samples_per_ray >= 1 && max_samples_per_ray <= 4096,
                    "render.max_samples_per_ray must be in [1, 4096], got ",
                    max_samples_per_ray);
  prune.Check();
  for (int k = 0; k < 3; ++k) {
    WSNERF_USER_CHECK(std::isfinite(background[k]), "render.background[", k, "] is not finite");
  }
}

double RenderStepSize(const RenderOptions& options) {
  return (options.far - options.near) / options.max_samples_per_ray;
}

namespace {

// The density trunk of every marched sample without autograd, in chunks that bound the
// activations' memory: its sigma decides which samples to keep.
at::Tensor TrunkNoGrad(RadianceField& field, const at::Tensor& origins,
                       const at::Tensor& directions, const PackedSamples& samples) {
  torch::NoGradGuard no_grad;
  const int64_t m = samples.NumSamples();
  const int64_t chunk = int64_t(1) << 18;
  std::vector<at::Tensor> parts;
  for (int64_t b = 0; b < m; b += chunk) {
    const int64_t e = std::min(m, b + chunk);
    const at::Tensor idx = samples.ray_indices.slice(0, b, e);
    const at::Tensor pos = origins.detach().index_select(0, idx) +
                           samples.t.slice(0, b, e).unsqueeze(1) *
                               directions.detach().index_select(0, idx);
    parts.push_back(field.QueryTrunk(pos));
  }
  return parts.size() == 1 ? parts[0] : at::cat(parts);
}

}  // namespace

RenderOutput Render(RadianceField& field, const Rays& rays, const RenderOptions& options,
                    const OccupancyGrid* occupancy) {
  options.Check();
  WSNERF_CHECK(rays.origins.defined() && rays.directions.defined(), "rays are empty");
  const at::Tensor origins = rays.origins.to(at::kFloat);
  const at::Tensor directions = rays.directions.to(at::kFloat);
  const int64_t num_rays = origins.size(0);
  WSNERF_CHECK(!options.random_background ||
                   (options.rays_per_background >= 1 &&
                    num_rays % options.rays_per_background == 0),
               "render: ", num_rays, " rays do not split into background groups of ",
               options.rays_per_background);
  MarchOptions march;
  march.near = options.near;
  march.far = options.far;
  march.max_samples = options.max_samples_per_ray;
  at::Tensor jitter;
  if (options.stratified) jitter = at::rand({num_rays}, at::kFloat).to(origins.device());
  at::Tensor occ;
  int res = 1;
  if (occupancy != nullptr && options.use_occupancy) {
    occ = occupancy->binary().to(origins.device());
    res = occupancy->resolution();
  }
  PackedSamples samples = MarchRays(origins.detach(), directions.detach(), march,
                                    field.options().contraction, jitter, occ, res);
  const int64_t marched = samples.NumSamples();
  // Without autograd (test, probe and hook renders) the trunk that decided the pruning is also
  // the colour query's: its kept rows are shaded instead of running the trunk again (a row
  // depends on its own sample only; bf16 matrix products over another number of rows may round
  // differently). Measured: the main job's ws-nerf hooks 57 -> 38 s, test renders 1.1 -> 0.7 s.
  // With autograd the kept samples are queried again, so that the graph holds only them.
  at::Tensor kept_trunk;
  if (options.prune.Enabled() && marched > 0) {
    const at::Tensor trunk = TrunkNoGrad(field, origins, directions, samples);
    const at::Tensor keep = ContributingSamples(
        field.TrunkDensity(trunk),
        samples.dt * directions.detach().norm(2, 1).index_select(0, samples.ray_indices),
        samples.ray_offsets, options.prune);
    samples = SelectSamples(samples, keep);
    if (!at::GradMode::is_enabled()) {
      kept_trunk = trunk.index_select(0, at::nonzero(keep).squeeze(1));
    }
  }
  const at::Tensor& idx = samples.ray_indices;
  // Positions carry autograd to the (possibly pose-dependent) origins and directions. They come
  // before dt: the order in which the graph's nodes are made is the order in which the ray
  // gradients are summed (bad-nerf's poses drifted by 1e-8 when it changed).
  at::Tensor pos;
  if (!kept_trunk.defined()) {
    pos = origins.index_select(0, idx) + samples.t.unsqueeze(1) * directions.index_select(0, idx);
  }
  // World-space step length: dt in units of |d| times |d|.
  at::Tensor dt = samples.dt * directions.norm(2, 1).index_select(0, idx);
  const FieldOutput field_out = kept_trunk.defined()
                                    ? field.ShadeTrunkPacked(kept_trunk, directions, idx)
                                    : field.QueryPacked(pos, directions, idx);
  const CompositeOutput comp =
      Composite(field_out.sigma, field_out.rgb, samples.t, dt, samples.ray_offsets);
  RenderOutput out;
  at::Tensor background =
      options.random_background
          ? at::rand({num_rays / options.rays_per_background, 3}, at::kFloat)
                .repeat_interleave(options.rays_per_background, 0)
                .to(origins.device())
          : at::tensor({options.background[0], options.background[1], options.background[2]},
                       at::kDouble)
                .to(origins.device(), at::kFloat);
  out.rgb = comp.rgb + (1 - comp.accumulation).unsqueeze(1) * background;
  out.depth = comp.depth;
  out.accumulation = comp.accumulation;
  out.num_samples = samples.NumSamples();
  out.num_marched_samples = marched;
  return out;
}

RenderOutput RenderNoGrad(RadianceField& field, const Rays& rays, const RenderOptions& options,
                          const OccupancyGrid* occupancy, int64_t chunk_rays) {
  WSNERF_CHECK(chunk_rays >= 1, "chunk_rays must be >= 1");
  torch::NoGradGuard no_grad;
  const int64_t n = rays.Size();
  std::vector<at::Tensor> rgb, depth, acc;
  RenderOutput out;
  for (int64_t b = 0; b < n; b += chunk_rays) {
    const int64_t e = std::min(n, b + chunk_rays);
    Rays chunk{rays.origins.slice(0, b, e), rays.directions.slice(0, b, e)};
    RenderOutput part = Render(field, chunk, options, occupancy);
    rgb.push_back(part.rgb);
    depth.push_back(part.depth);
    acc.push_back(part.accumulation);
    out.num_samples += part.num_samples;
    out.num_marched_samples += part.num_marched_samples;
  }
  if (n == 0) {
    out.rgb = at::zeros({0, 3}, at::kFloat);
    out.depth = at::zeros({0}, at::kFloat);
    out.accumulation = at::zeros({0}, at::kFloat);
    return out;
  }
  out.rgb = at::cat(rgb);
  out.depth = at::cat(depth);
  out.accumulation = at::cat(acc);
  return out;
}

}  // namespace wsnerf
