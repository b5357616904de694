// Quality check (label `slow`, minutes per method on 2 cores): on the quick preset's motion-blur
// test scenes, sharp-oracle > bad-nerf > nerf in test-view PSNR on every scene, and
// sharp-oracle >= 22 dB. Scenes come from WSNERF_QUALITY_SCENES (a folder of scene folders, e.g.
// OUT/motion/test of `wsnerf generate --preset quick`); without it the test is skipped.
// Extra --set overrides for every run: WSNERF_QUALITY_SET="iterations=3000;...".
// Prints a PSNR table with iterations and wall time per method. Each run is the `wsnerf train`
// program itself, so the timings are those of the product (its process settings: quiet thread
// pools, all cores, freed memory kept), not of a test binary.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

// ctest runs the test in build/methods: a relative WSNERF_QUALITY_SCENES is taken relative to
// the source tree (where `wsnerf quick` writes runs/quick/data) when it is not found from there.
std::vector<std::string> QualityScenes() {
  const char* env = std::getenv("WSNERF_QUALITY_SCENES");
  if (env == nullptr) return {};
  fs::path root = env;
  if (root.is_relative() && !fs::is_directory(root)) root = fs::path(WSNERF_SOURCE_DIR) / root;
  if (!fs::is_directory(root)) {
    ADD_FAILURE() << "WSNERF_QUALITY_SCENES=" << env << ": no such folder (also tried " << root
                  << ")";
    return {};
  }
  std::vector<std::string> scenes;
  for (const auto& entry : fs::directory_iterator(root)) {
    if (entry.is_directory()) scenes.push_back(entry.path().string());
  }
  std::sort(scenes.begin(), scenes.end());
  return scenes;
}

TEST(Quality, SharpOracleBeatsBadNerfBeatsNerfOnQuickMotionScenes) {
  std::vector<std::string> overrides;
  if (const char* env = std::getenv("WSNERF_QUALITY_SET")) {
    std::stringstream in(env);
    std::string item;
    while (std::getline(in, item, ';')) if (!item.empty()) overrides.push_back(item);
  }
  const std::string runs = wsnerf::testing::MakeTempDir("quality_runs");
  const std::vector<std::string> scenes = QualityScenes();
  if (scenes.empty()) {
    GTEST_SKIP() << "set WSNERF_QUALITY_SCENES to the motion test scenes of the quick preset: "
                    "wsnerf generate --preset quick --out DATA, then DATA/motion/test";
  }
  std::printf("| scene | method | PSNR | SSIM | iterations | train s | rays/s |\n");
  for (const std::string& scene : scenes) {
    std::map<std::string, double> psnr;
    for (const char* method : {"nerf", "bad-nerf", "sharp-oracle"}) {
      const std::string out = runs + "/" + fs::path(scene).filename().string() + "/" + method;
      std::string command = std::string(WSNERF_EXE) + " train --preset quick --method " + method +
                            " --scene '" + scene + "' --out '" + out + "'";
      for (const std::string& item : overrides) command += " --set '" + item + "'";
      const wsnerf::testing::CommandResult run = wsnerf::testing::RunCommand(command);
      ASSERT_EQ(run.exit_code, 0) << command << "\n" << run.output;
      const Json r = ReadJsonFile(out + "/results.json");
      psnr[method] = r["mean"]["psnr"].get<double>();
      std::printf("| %s | %s | %.2f | %.4f | %d | %.0f | %.0f |\n",
                  fs::path(scene).filename().c_str(), method, psnr[method],
                  r["mean"]["ssim_deblurnerf"].get<double>(), r["training"]["iterations"].get<int>(),
                  r["timings"]["train_seconds"].get<double>(),
                  r["timings"]["rays_per_second"].get<double>());
      std::fflush(stdout);
    }
    EXPECT_GT(psnr["sharp-oracle"], psnr["bad-nerf"]) << scene;
    EXPECT_GT(psnr["bad-nerf"], psnr["nerf"]) << scene;
    EXPECT_GE(psnr["sharp-oracle"], 22.0) << scene;
  }
}

}  // namespace
}  // namespace wsnerf
