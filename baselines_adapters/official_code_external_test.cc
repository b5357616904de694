// Label `external` (not in CI: it needs Debian's python3-torch, the official repositories and
// minutes to hours of CPU). Run it with
//   sudo bash ci/install_deps.sh --external
//   WSNERF_REPO_DEBLUR_NERF=... WSNERF_REPO_BAD_NERF=... ctest --test-dir build -L external
// (baselines_adapters/README.md says how to get each repository at its spec's commit).
//   - cpu_shim.py runs a program written for CUDA on the CPU: default tensor type, .cuda() of
//     tensors and modules, empty_cache, a missing tensorboardX, a vendored LPIPS that would
//     download AlexNet; its record counts every patch.
//   - The official Deblur-NeRF and BAD-NeRF programs, unchanged, through `wsnerf adapter all`
//     on a tiny generated motion scene (short runs: a few minutes each on 2 cores): their renders
//     scored by our metrics, the shim and the commit in results.json, a row in Table I.
// A case whose repository variable is unset is skipped.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/json_config.h"
#include "datasets/tiny_scene_test_fixture.h"
#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;
using testing::Wsnerf;

const char kPython[] = "/usr/bin/python3";
std::string Shim() { return std::string(WSNERF_SOURCE_DIR) + "/baselines_adapters/cpu_shim.py"; }
bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }
bool DebianTorch() {
  return testing::RunCommand(std::string(kPython) + " -c 'import torch'").exit_code == 0;
}

class OfficialCodeTest : public TinyMotionSceneTest {
 protected:
  // `wsnerf adapter all` of the official program in $env_var with short-run settings; the
  // results.json it wrote.
  static Json RunOfficial(const std::string& method, const char* env_var, const std::string& sets) {
    const char* repo = std::getenv(env_var);
    const std::string run = *dir_ + "/runs/m/motion/scene000/external+" + method + "/seed0";
    const auto r = Wsnerf("adapter all --method external:" + method + " --scene " + Scene() +
                          " --out " + run + " --dataset motion --repo " + repo + " --python " +
                          kPython + " " + sets);
    EXPECT_EQ(r.exit_code, 0) << r.output << testing::ReadText(run + "/external/log.txt");
    if (r.exit_code != 0) return Json();
    return ReadJsonFile(run + "/results.json");
  }
  static void ExpectShimAndRow(const Json& results, const std::string& method) {
    EXPECT_EQ(results["method"], "external:" + method);
    EXPECT_EQ(results["count"], 5);
    const Json& ext = results["external"];
    EXPECT_EQ(ext["shim"]["exit_status"], 0) << ext["shim"];
    EXPECT_EQ(ext["shim"]["device"], "cpu");
    EXPECT_GE(ext["shim"]["patches"].value("set_default_tensor_type(cuda)", 0), 1) << ext["shim"];
    EXPECT_GE(ext["shim"]["patches"].value("Tensor.cuda", 0), 1) << ext["shim"];
    EXPECT_EQ(ext["repository"]["commit"], ext["repository"]["checked_commit"])
        << "the repository is not at the commit the spec was checked against";
    const auto t = Wsnerf("tables " + *dir_ + "/runs --out " + *dir_ + "/tables_" + method);
    ASSERT_EQ(t.exit_code, 0) << t.output;
    EXPECT_TRUE(Has(ReadFileToString(*dir_ + "/tables_" + method + "/table1.md"),
                    "| external:" + method + " |"));
  }
};

TEST_F(OfficialCodeTest, ShimRunsACudaProgramOnTheCpu) {
  if (!DebianTorch()) GTEST_SKIP() << kPython << " has no torch (bash ci/install_deps.sh --external)";
  const std::string repo = *dir_ + "/fake_repo";
  WriteFileAtomic(repo + "/lpips/__init__.py", "");
  WriteFileAtomic(repo + "/lpips/lpips.py",
                  "class LPIPS:\n"
                  "    def __init__(self):\n"
                  "        raise RuntimeError('would download the AlexNet weights')\n");
  WriteFileAtomic(repo + "/train.py",
                  "import json, sys, torch\n"
                  "from tensorboardX import SummaryWriter\n"
                  "from lpips.lpips import LPIPS\n"
                  "torch.set_default_tensor_type('torch.cuda.FloatTensor')\n"
                  "x = torch.ones(3).cuda()\n"
                  "m = torch.nn.Linear(3, 1).cuda()\n"
                  "torch.cuda.empty_cache()\n"
                  "SummaryWriter('tb').add_scalar('loss', 1.0, 0)\n"
                  "v = LPIPS()(x, x).item()\n"
                  "json.dump({'device': str(m(x).device), 'lpips': repr(v), 'argv': sys.argv[1:],\n"
                  "           'default': str(torch.zeros(1).dtype)}, open('out.json', 'w'))\n");
  auto r = testing::RunCommand(std::string(kPython) + " " + Shim() + " --threads 1 --seed 3 --record " +
                               *dir_ + "/shim.json -- " + repo + " train.py --flag 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json out = ReadJsonFile(repo + "/out.json");
  EXPECT_EQ(out["device"], "cpu");
  EXPECT_EQ(out["lpips"], "nan");
  EXPECT_EQ(out["default"], "torch.float32");
  EXPECT_EQ(out["argv"], Json::array({"--flag", "1"}));
  const Json rec = ReadJsonFile(*dir_ + "/shim.json");
  EXPECT_EQ(rec["exit_status"], 0);
  EXPECT_EQ(rec["seed"], 3);
  for (const char* patch : {"set_default_tensor_type(cuda)", "Tensor.cuda", "Module.cuda",
                            "cuda.empty_cache", "LPIPS() -> nan"})
    EXPECT_EQ(rec["patches"].value(patch, 0), 1) << patch << " " << rec;
  // The program's own failure is its exit status, recorded.
  WriteFileAtomic(repo + "/fail.py", "raise ValueError('official code failed')\n");
  r = testing::RunCommand(std::string(kPython) + " " + Shim() + " --record " + *dir_ +
                          "/fail.json -- " + repo + " fail.py");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_TRUE(Has(r.output, "official code failed")) << r.output;
  EXPECT_EQ(ReadJsonFile(*dir_ + "/fail.json")["exit_status"], 3);
}

// Floors: the renders must be the scene, not noise or a misaligned field. Measured on this
// scene (tiny motion, generator seed 0) at these settings, 2 cores, 2026-12-24: Deblur-NeRF
// 16.61 dB (246 s), BAD-NeRF 16.14 dB (468 s); the floors leave 1.6 dB for the official code's
// own randomness (torch is seeded by the shim, numpy by the programs).
constexpr double kDeblurNerfFloor = 15.0;
constexpr double kBadNerfFloor = 14.5;

TEST_F(OfficialCodeTest, OfficialDeblurNerfThroughTheAdapter) {
  if (std::getenv("WSNERF_REPO_DEBLUR_NERF") == nullptr) GTEST_SKIP() << "WSNERF_REPO_DEBLUR_NERF unset";
  if (!DebianTorch()) GTEST_SKIP() << kPython << " has no torch (bash ci/install_deps.sh --external)";
  const Json results = RunOfficial("deblur-nerf", "WSNERF_REPO_DEBLUR_NERF",
                                   "--set iterations=300 --set kernel_start=100 --set rays=128 "
                                   "--set samples=16 --set importance=32 --set netwidth=128 "
                                   "--set chunk=4096");
  ASSERT_FALSE(results.is_null());
  ExpectShimAndRow(results, "deblur-nerf");
  EXPECT_GT(results["mean"]["psnr"].get<double>(), kDeblurNerfFloor) << results["mean"];
  std::printf("official deblur-nerf, 300 iterations: psnr %.3f ssim %.4f, %.0f s\n",
              results["mean"]["psnr"].get<double>(), results["mean"]["ssim_deblurnerf"].get<double>(),
              results["timings"]["train_seconds"].get<double>());
}

TEST_F(OfficialCodeTest, OfficialBadNerfThroughTheAdapter) {
  if (std::getenv("WSNERF_REPO_BAD_NERF") == nullptr) GTEST_SKIP() << "WSNERF_REPO_BAD_NERF unset";
  if (!DebianTorch()) GTEST_SKIP() << kPython << " has no torch (bash ci/install_deps.sh --external)";
  const Json results = RunOfficial("bad-nerf", "WSNERF_REPO_BAD_NERF",
                                   "--set iterations=300 --set rays=290 --set virtual_views=5 "
                                   "--set samples=16 --set importance=32 --set chunk=4096 "
                                   "--set novel_view_steps=10");
  ASSERT_FALSE(results.is_null());
  ExpectShimAndRow(results, "bad-nerf");
  EXPECT_GT(results["mean"]["psnr"].get<double>(), kBadNerfFloor) << results["mean"];
  std::printf("official bad-nerf, 300 iterations: psnr %.3f ssim %.4f, %.0f s\n",
              results["mean"]["psnr"].get<double>(), results["mean"]["ssim_deblurnerf"].get<double>(),
              results["timings"]["train_seconds"].get<double>());
}

}  // namespace
}  // namespace wsnerf
