#include "core/sha256.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

TEST(Sha256Test, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256Test, FilesAndTensors) {
  const std::string dir = testing::MakeTempDir("sha");
  WriteFileAtomic(dir + "/abc", "abc");
  EXPECT_EQ(Sha256File(dir + "/abc"), Sha256Hex("abc"));
  EXPECT_THROW(Sha256File(dir + "/missing"), FileError);
  at::Tensor a = at::arange(6, at::kFloat).reshape({2, 3});
  EXPECT_EQ(Sha256Tensor(a), Sha256Tensor(a.clone()));
  EXPECT_EQ(Sha256Tensor(a.t()), Sha256Tensor(a.t().contiguous()));
  EXPECT_NE(Sha256Tensor(a), Sha256Tensor(a.reshape({3, 2})));
  EXPECT_NE(Sha256Tensor(a), Sha256Tensor(a.to(at::kDouble)));
  std::filesystem::remove_all(dir);
  // The shared NIQE model's published hash.
  EXPECT_EQ(Sha256File(testing::SharedData("niqe/modelparameters.mat")),
            "fa2aa4d12dd9595c3fb6bf8b4e1a15c79d5d1469238d0901c88dead195be578d");
}

}  // namespace
}  // namespace wsnerf
