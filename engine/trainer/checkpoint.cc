#include "engine/trainer/checkpoint.h"

#include <torch/nn/module.h>
#include <torch/optim/optimizer.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <cstring>
#include <filesystem>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace wsnerf {

at::Tensor StringToTensor(const std::string& s) {
  at::Tensor t = at::empty({static_cast<int64_t>(s.size())}, at::kByte);
  if (!s.empty()) std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  return t;
}

std::string TensorToString(const at::Tensor& t) {
  at::Tensor c = t.to(at::kByte).contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()),
                     static_cast<size_t>(c.numel()));
}

at::Tensor OptimizerToTensor(const torch::optim::Optimizer& optimizer) {
  torch::serialize::OutputArchive archive;
  optimizer.save(archive);
  std::ostringstream out;
  archive.save_to(out);
  return StringToTensor(out.str());
}

void LoadOptimizerFromTensor(torch::optim::Optimizer* optimizer, const at::Tensor& bytes,
                             const std::string& what) {
  try {
    std::istringstream in(TensorToString(bytes));
    torch::serialize::InputArchive archive;
    archive.load_from(in);
    optimizer->load(archive);
  } catch (const std::exception& e) {
    throw UserError(what + ": optimizer state does not load (" + e.what() + ")");
  }
}

void AppendModuleState(const torch::nn::Module& module, const std::string& prefix,
                       std::map<std::string, at::Tensor>* state) {
  for (const auto& item : module.named_parameters()) (*state)[prefix + item.key()] = item.value().detach();
  for (const auto& item : module.named_buffers()) (*state)[prefix + item.key()] = item.value().detach();
}

void LoadModuleState(torch::nn::Module& module, const std::string& prefix,
                     const std::map<std::string, at::Tensor>& state) {
  at::NoGradGuard no_grad;
  for (auto& item : module.named_parameters()) {
    item.value().copy_(RequireState(state, prefix + item.key(), item.value().sizes()));
  }
  for (auto& item : module.named_buffers()) {
    item.value().copy_(RequireState(state, prefix + item.key(), item.value().sizes()));
  }
}

const at::Tensor& RequireState(const std::map<std::string, at::Tensor>& state,
                               const std::string& key, at::IntArrayRef shape) {
  auto it = state.find(key);
  WSNERF_USER_CHECK(it != state.end(), "checkpoint hook state lacks '", key,
                    "' (made with a different method or configuration?)");
  WSNERF_USER_CHECK(shape.empty() || it->second.sizes() == shape, "checkpoint hook state '", key,
                    "' has shape ", it->second.sizes(), " but the configuration needs ", shape);
  return it->second;
}

void SaveCheckpoint(const std::string& path, const CheckpointData& data,
                    const torch::optim::Optimizer* optimizer) {
  torch::serialize::OutputArchive archive;
  archive.write("step", at::full({1}, data.step, at::kLong));
  Json names = Json::array();
  for (const auto& [name, tensor] : data.tensors) {
    names.push_back(name);
    archive.write("t." + name, tensor.detach().to(at::kCPU).contiguous());
  }
  Json meta = data.meta;
  meta["tensor_names"] = names;
  archive.write("meta", StringToTensor(meta.dump()));
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive opt;
    optimizer->save(opt);
    archive.write("optimizer", opt);
  }
  std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) CreateDirectories(parent.string());
  WriteFileAtomicWith(path, [&](const std::string& temp) { archive.save_to(temp); });
}

CheckpointData LoadCheckpoint(const std::string& path, torch::optim::Optimizer* optimizer) {
  WSNERF_FILE_CHECK(std::filesystem::exists(path), path, "checkpoint not found");
  CheckpointData data;
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    at::Tensor step, meta;
    archive.read("step", step);
    archive.read("meta", meta);
    data.step = step.item<int64_t>();
    data.meta = Json::parse(TensorToString(meta));
    for (const auto& name : data.meta.at("tensor_names")) {
      at::Tensor t;
      archive.read("t." + name.get<std::string>(), t);
      data.tensors[name.get<std::string>()] = t;
    }
    data.meta.erase("tensor_names");
    if (optimizer != nullptr) {
      torch::serialize::InputArchive opt;
      archive.read("optimizer", opt);
      optimizer->load(opt);
    }
  } catch (const UserError&) {
    throw;
  } catch (const std::exception& e) {
    throw FileError(path, std::string("corrupt checkpoint: ") + e.what());
  }
  return data;
}

}  // namespace wsnerf
