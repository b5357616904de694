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

namespace torch::nn {
class Module;
}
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

// A hook's optimizer state (Adam moments, step counts) as one uint8 tensor, so that it travels
// in TrainerHooks::State() and resumes exactly.
at::Tensor OptimizerToTensor(const torch::optim::Optimizer& optimizer);
void LoadOptimizerFromTensor(torch::optim::Optimizer* optimizer, const at::Tensor& bytes,
                             const std::string& what);

// Parameters and buffers of a module as prefix + name -> tensor, and back (every key must be
// present with the module's shape; UserError naming the key otherwise).
void AppendModuleState(const torch::nn::Module& module, const std::string& prefix,
                       std::map<std::string, at::Tensor>* state);
void LoadModuleState(torch::nn::Module& module, const std::string& prefix,
                     const std::map<std::string, at::Tensor>& state);

// state[key] when present with `shape` (empty shape: any); UserError naming the key otherwise.
const at::Tensor& RequireState(const std::map<std::string, at::Tensor>& state,
                               const std::string& key, at::IntArrayRef shape = {});

}  // namespace wsnerf
