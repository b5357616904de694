#pragma once
// train-deblur's training batches: random crops of the training views with flips and
// transpositions, and Ng's render input beside the blurry crop. Internal to networks/.

#include <ATen/ATen.h>

#include <cstdint>

#include "networks/deblur_data.h"
#include "networks/deblur_training.h"

namespace wsnerf::deblur {

struct Batch {
  at::Tensor input;  // [B,3|6,S,S]
  at::Tensor sharp;  // [B,3,S,S]
};

// One of the 8 rotations/reflections (flips in 0..7) of a [C,H,W] tensor.
at::Tensor Augment(at::Tensor t, int flips);

// The batch of (seed, stage, step): a function of those alone, so a resumed run draws the
// same crops. guided: the input is [blurry, render] (the bootstrap render when the view has
// one, else a proxy drawn on the crop).
Batch MakeBatch(const DeblurData& data, const DeblurTrainingOptions& o, bool guided, uint64_t seed,
                int stage, int64_t step);

}  // namespace wsnerf::deblur
