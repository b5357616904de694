#pragma once
// For end-to-end tests that run the wsnerf executable (adapters, peak memory): one tiny generated
// motion scene (`wsnerf generate --preset tiny --split motion`, generator seed 0) in a scratch
// folder per test program.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/testing.h"

namespace wsnerf {

class TinyMotionSceneTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir("tiny_scene"));
    const auto r = testing::Wsnerf(
        "generate --preset tiny --split motion --train-scenes 0 --no-preview --quiet --out " + *dir_ + "/data");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static std::string Scene() { return *dir_ + "/data/motion/test/scene000"; }
  static inline std::string* dir_ = nullptr;
};

}  // namespace wsnerf
