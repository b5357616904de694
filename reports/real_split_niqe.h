#pragma once
// How the main job scores the real-like split with NIQE. The official 96-px model ranks blurry
// above sharp on the generator's real-like views at the quick and tiny sizes (0 of 29 views at
// 192x128 on seeds 0, 1, 100-102, and still no more than 18 of 29 at 576x384: datasets/README.md),
// so the split is scored with a pristine model fitted at 32-px blocks on the sharp GT of the
// generator's motion training scenes (never the evaluated scenes), and the job checks on the
// split's own views that this model orders the sharp GT (DATA/real/sharp/, outside the
// evaluated split) below the blurry inputs, view by view. The tables name model, block size and
// the check's count.

#include <string>

#include "core/json_config.h"

namespace wsnerf {

struct MatrixSpec;

struct RealSplitNiqe {
  std::string model_path;  // DATA/niqe/real_split_b32.json ("" when the data has no real split)
  int block_size = 0;
  Json ordering;           // the in-domain model's check (metrics/niqe_ordering.h ToJson)
  Json official_ordering;  // the same check with the official model at 96-px blocks
};

// Fits the model on DATA/motion/train/*, checks it (and the official model) on every
// DATA/real/test scene against DATA/real/sharp/<scene>, writes DATA/niqe/real_split_ordering.json
// and the model with the check in its "info" (so that every run scored by it records it).
RealSplitNiqe PrepareRealSplitNiqe(const std::string& data_dir);

// Datasets named "real" score their NIQE with `niqe` unless their "set" already names a model.
void UseRealSplitNiqe(const RealSplitNiqe& niqe, MatrixSpec* spec);

}  // namespace wsnerf
