#pragma once
// Occupancy grid for empty-space skipping (nerfacc OccGridEstimator semantics, one level): a
// res^3 grid over the contracted unit cube holding an EMA-max of the opacity sigma * step_size
// evaluated at jittered points in each cell; a cell is occupied when its value exceeds
// min(mean of all cells, threshold), and every cell while the grid has no structure (all values
// equal up to 1% relative: an untrained field). Updated every `update_every` steps: all cells
// during warm-up, then a random quarter of the cells plus the occupied ones.

#include <ATen/ATen.h>

#include <cstdint>

namespace wsnerf {

class RadianceField;

struct OccupancyGridOptions {
  // Cells per axis (over the unit cube after contraction).
  int resolution = 64;
  // Opacity threshold (nerfacc occ_thre).
  double threshold = 0.01;
  // EMA decay of the cell values.
  double ema_decay = 0.95;
  // Steps during which every cell is re-evaluated on each update.
  int warmup_steps = 256;
  // UpdateEveryNSteps updates when step % update_every == 0.
  int update_every = 16;

  void Check() const;
};

class OccupancyGrid {
 public:
  explicit OccupancyGrid(const OccupancyGridOptions& options = {});

  // Calls Update when step % update_every == 0; returns whether it did.
  bool UpdateEveryNSteps(RadianceField& field, int64_t step, double step_size);
  // Re-evaluates cells (no gradient) and refreshes the binary mask. step_size is the world
  // distance between samples (RenderStepSize(render options) times a typical |d|).
  void Update(RadianceField& field, int64_t step, double step_size);
  // Marks every cell occupied (the state before training).
  void Reset();

  int resolution() const { return options_.resolution; }
  // float32 [res^3] EMA values (x-major: index = (ix * res + iy) * res + iz).
  const at::Tensor& values() const { return values_; }
  // uint8 [res^3], 1 = occupied.
  const at::Tensor& binary() const { return binary_; }
  double OccupiedFraction() const;
  // Restore from a checkpoint (values as returned by values()).
  void SetValues(const at::Tensor& values);

 private:
  void RefreshBinary();

  OccupancyGridOptions options_;
  at::Tensor values_;
  at::Tensor binary_;
};

}  // namespace wsnerf
