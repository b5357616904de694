#pragma once
// Training checkpoints: named tensors (field parameters and buffers, occupancy grid, trajectory
// offsets, generator states, hook state), a JSON block of counters, and the optimizer state, in
// one libtorch archive written atomically (temp file + rename), so that a killed run always
// leaves the last good checkpoint in place.

#include <ATen/ATen.h>

#include <cstdint>
#include <map>
#include <string>

#include "core/json_config.h"

namespace torch::optim {
class Optimizer;
}

namespace wsnerf {

struct CheckpointData {
  int64_t step = 0;                             // completed iterations
  std::map<std::string, at::Tensor> tensors;    // name -> tensor (CPU copies are stored)
  Json meta = Json::object();                   // counters, options hash, ...
};

void SaveCheckpoint(const std::string& path, const CheckpointData& data,
                    const torch::optim::Optimizer* optimizer);
// FileError when missing or corrupt. The optimizer state is loaded when `optimizer` is given.
CheckpointData LoadCheckpoint(const std::string& path, torch::optim::Optimizer* optimizer);

// Strings (generator states, JSON) as uint8 tensors.
at::Tensor StringToTensor(const std::string& s);
std::string TensorToString(const at::Tensor& t);

}  // namespace wsnerf
