// Fault injection into weight loading (issue 14, item 4c): weight files with the right tensor
// names but a wrong shape, a non-float dtype or a NaN/Inf are refused by every loader (NAFNet,
// DINOv2, LPIPS) with the file's path and the tensor's name, and a refused file leaves the
// network as it was. (The trainer's NaN faults are engine/trainer/trainer_faults_test.cc.)
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/testing.h"
#include "metrics/lpips.h"
#include "networks/dinov2.h"
#include "networks/nafnet.h"

namespace wsnerf {
namespace {

using TensorMap = std::map<std::string, at::Tensor>;

TensorMap StateOf(torch::nn::Module& net) {
  TensorMap out;
  for (const auto& item : net.named_parameters()) out[item.key()] = item.value().detach().clone();
  return out;
}

// The three faults, each a copy of `good` with one tensor changed; `key` is the tensor changed.
struct WeightFault {
  std::string what, key, expected_in_message;
  TensorMap tensors;
};
std::vector<WeightFault> Faults(const TensorMap& good, const std::string& key) {
  std::vector<WeightFault> faults;
  TensorMap shape = good;
  shape[key] = at::zeros({good.at(key).numel() + 1});
  faults.push_back({"wrong shape", key, "has shape", shape});
  TensorMap nan = good;
  nan[key] = good.at(key).clone();
  nan[key].view(-1)[0] = std::numeric_limits<float>::quiet_NaN();
  faults.push_back({"NaN", key, "", nan});
  TensorMap inf = good;
  inf[key] = good.at(key).clone();
  inf[key].view(-1)[inf[key].numel() - 1] = -std::numeric_limits<float>::infinity();
  faults.push_back({"-Inf", key, "", inf});
  TensorMap dtype = good;
  dtype[key] = at::zeros(good.at(key).sizes(), at::kInt);
  faults.push_back({"integer dtype", key, "", dtype});
  return faults;
}

// Loads every fault through `load`, which must throw a UserError naming the file and the key,
// and leave `net` unchanged.
template <typename Load>
void ExpectRefused(const std::string& dir, const std::vector<WeightFault>& faults,
                   torch::nn::Module* net, const Load& load) {
  const TensorMap before = net ? StateOf(*net) : TensorMap{};
  int i = 0;
  for (const WeightFault& fault : faults) {
    const std::string path = dir + "/fault" + std::to_string(i++) + ".safetensors";
    WriteSafetensors(path, fault.tensors);
    try {
      load(path);
      ADD_FAILURE() << fault.what << ": accepted";
    } catch (const UserError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path), std::string::npos) << fault.what << ": " << message;
      EXPECT_NE(message.find("'" + fault.key + "'"), std::string::npos) << fault.what << ": " << message;
      if (!fault.expected_in_message.empty()) {
        EXPECT_NE(message.find(fault.expected_in_message), std::string::npos) << message;
      }
    }
    if (net) {
      for (const auto& [name, value] : StateOf(*net)) {
        EXPECT_TRUE(at::equal(value, before.at(name))) << fault.what << ": changed " << name;
      }
    }
  }
}

TEST(WeightFaults, NafNetRefusesWrongShapesDtypesAndNonFiniteValuesWithPathAndKey) {
  NafNetOptions o;
  o.width = 4;
  o.encoder_blocks = {1, 1};
  o.decoder_blocks = {1, 1};
  NafNet net(o);
  const TensorMap good = NafNetStateDict(*net);
  const std::string dir = testing::MakeTempDir("weights_nafnet");
  WriteSafetensors(dir + "/good.safetensors", good);
  EXPECT_NO_THROW(LoadNafNetWeights(*net, dir + "/good.safetensors"));
  const std::string key = good.rbegin()->first;
  ExpectRefused(dir, Faults(good, key), net.ptr().get(),
                [&](const std::string& path) { LoadNafNetWeights(*net, path); });
  std::filesystem::remove_all(dir);
}

TEST(WeightFaults, Dinov2RefusesWrongShapesDtypesAndNonFiniteValuesWithPathAndKey) {
  Dinov2Options o;
  o.embed_dim = 32;
  o.num_heads = 4;
  o.depth = 1;
  o.pretrain_grid = 4;
  Dinov2 net(o);
  const TensorMap good = StateOf(*net);
  const std::string dir = testing::MakeTempDir("weights_dinov2");
  WriteSafetensors(dir + "/good.safetensors", good);
  EXPECT_NO_THROW(LoadDinov2Weights(*net, dir + "/good.safetensors"));
  ExpectRefused(dir, Faults(good, "blocks.0.attn.qkv.weight"), net.ptr().get(),
                [&](const std::string& path) { LoadDinov2Weights(*net, path); });
  std::filesystem::remove_all(dir);
}

TEST(WeightFaults, LpipsRefusesWrongShapesAndNonFiniteValuesWithPathAndKey) {
  // A file with LPIPS alex's names and shapes (metrics/lpips.cc; values do not matter here).
  TensorMap good;
  const struct {
    const char* key;
    int64_t in, out, kernel;
  } convs[] = {{"net.slice1.0", 3, 64, 11}, {"net.slice2.3", 64, 192, 5}, {"net.slice3.6", 192, 384, 3},
               {"net.slice4.8", 384, 256, 3}, {"net.slice5.10", 256, 256, 3}};
  for (int k = 0; k < 5; ++k) {
    const auto& c = convs[k];
    good[std::string(c.key) + ".weight"] = at::rand({c.out, c.in, c.kernel, c.kernel});
    good[std::string(c.key) + ".bias"] = at::rand({c.out});
    good["lin" + std::to_string(k) + ".model.1.weight"] = at::rand({1, c.out, 1, 1});
  }
  const std::string dir = testing::MakeTempDir("weights_lpips");
  WriteSafetensors(dir + "/good.safetensors", good);
  ASSERT_NO_THROW((void)Lpips::FromFile(dir + "/good.safetensors", LpipsNet::kAlex));
  const std::string key = good.begin()->first;
  std::vector<WeightFault> faults = Faults(good, key);
  faults.pop_back();  // LPIPS converts any dtype to float (an integer tensor is a valid value)
  ExpectRefused(dir, faults, nullptr, [&](const std::string& path) {
    (void)Lpips::FromFile(path, LpipsNet::kAlex);
  });
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
