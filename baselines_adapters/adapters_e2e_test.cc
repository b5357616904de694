// End to end through the wsnerf executable: the stand-in external method
// (baselines_adapters/standin/nearest_sharpest_view.py, python3 from the standard library) runs
// the whole adapter path on a tiny generated scene (export -> run -> import, scored by our
// metrics), lands in Table I and in `regress`, runs again as a matrix entry external:standin of `wsnerf bench`
// (and is skipped there once done),
// and a missing repository, a failing command and missing renders are errors (exit 2) that name
// the method, the command and the log.

#include <gtest/gtest.h>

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
using AdapterE2eTest = TinyMotionSceneTest;

bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST_F(AdapterE2eTest, StandInRunsThroughTheAdapterIntoTableOne) {
  if (testing::RunCommand("python3 --version").exit_code != 0) GTEST_SKIP() << "no python3";
  const std::string run = *dir_ + "/runs/adapters/motion/scene000/external+standin/seed0";
  auto r = Wsnerf("adapter all --method external:standin --scene " + Scene() + " --out " + run +
                  " --dataset motion");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json results = ReadJsonFile(run + "/results.json");
  EXPECT_EQ(results["method"], "external:standin");
  EXPECT_EQ(results["protocol"], "blurrf");
  EXPECT_EQ(results["count"], 5);
  ASSERT_TRUE(results["mean"]["psnr"].is_number()) << results["mean"];
  ASSERT_TRUE(results["mean"]["ssim_deblurnerf"].is_number());
  EXPECT_GT(results["mean"]["psnr"].get<double>(), 10.0);
  EXPECT_EQ(results["mean"]["lpips_alex"], "absent");  // no weights given
  const Json& ext = results["external"];
  EXPECT_FALSE(ext["repository"]["commit"].get<std::string>().empty());
  ASSERT_EQ(ext["commands"].size(), 1u);
  EXPECT_TRUE(Has(ext["commands"][0].get<std::string>(), "nearest_sharpest_view.py --data ")) << ext;
  EXPECT_EQ(ext["exit_codes"], Json::array({0}));
  EXPECT_TRUE(fs::exists(ext["log"].get<std::string>()));
  for (const char* view : {"000", "008", "016", "024", "032"}) {
    EXPECT_TRUE(fs::exists(run + "/renders/test/" + view + ".png")) << view;
    EXPECT_TRUE(results["per_image"].contains(view)) << view;
  }
  // The renders are copies of training views, never of the sharp test images.
  EXPECT_NE(ReadFileToString(run + "/external/output/renders/008.png"),
            ReadFileToString(Scene() + "/nv/008.png"));
  // Table I holds the row, scored by our metrics.
  r = Wsnerf("tables " + *dir_ + "/runs/adapters --out " + *dir_ + "/tables");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string table = ReadFileToString(*dir_ + "/tables/table1.md");
  EXPECT_TRUE(Has(table, "| external:standin |")) << table;
  // ... and `regress` compares it like a native run.
  r = Wsnerf("regress --write-baseline " + *dir_ + "/baseline.json --results " + *dir_ + "/runs/adapters");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(ReadFileToString(*dir_ + "/baseline.json"), "external:standin"));
  r = Wsnerf("regress --baseline " + *dir_ + "/baseline.json --results " + *dir_ + "/runs/adapters");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "4 unchanged")) << r.output;
  EXPECT_TRUE(Has(r.output, "PASSED")) << r.output;
  std::printf("stand-in on tiny motion scene000: psnr %.3f ssim_deblurnerf %.4f\n",
              results["mean"]["psnr"].get<double>(), results["mean"]["ssim_deblurnerf"].get<double>());
}

TEST_F(AdapterE2eTest, MatrixEntryExternalStandInRunsAndIsSkippedWhenDone) {
  if (testing::RunCommand("python3 --version").exit_code != 0) GTEST_SKIP() << "no python3";
  WriteJsonFile(*dir_ + "/matrix.json", Json::parse(R"({
      "name": "ext", "preset": "tiny",
      "datasets": [{"name": "motion", "root": "data/motion/test", "scenes": ["scene000"]}],
      "methods": ["external:standin"], "seeds": [0],
      "overrides": ["iterations=10"],
      "external": {"external:standin": {"python": "python3", "set": ["k=2"]}}})"));
  auto r = Wsnerf("bench " + *dir_ + "/matrix.json --runs " + *dir_ + "/runs_m");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "1 jobs, 0 done, 1 to run")) << r.output;
  const std::string run = *dir_ + "/runs_m/ext/motion/scene000/external+standin/seed0";
  const Json results = ReadJsonFile(run + "/results.json");
  EXPECT_EQ(results["method"], "external:standin");
  EXPECT_TRUE(Has(results["external"]["commands"][0].get<std::string>(), "--k 2"));
  r = Wsnerf("bench " + *dir_ + "/matrix.json --runs " + *dir_ + "/runs_m");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "1 jobs, 1 done, 0 to run")) << r.output;
}

TEST_F(AdapterE2eTest, MissingRepositoryFailingCommandAndMissingRendersNameCommandAndLog) {
  if (testing::RunCommand("python3 --version").exit_code != 0) GTEST_SKIP() << "no python3";
  // No repository: export works, run names the method, the clone URL, the command and the log.
  const std::string dn = *dir_ + "/err/deblur-nerf";
  // A variable that names another: the test-set render step follows --set iterations.
  auto r = Wsnerf("adapter export --method deblur-nerf --scene " + Scene() + " --out " + dn +
                  " --set iterations=2400");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dn + "/export/data/poses_bounds.npy"));
  r = Wsnerf("adapter run --method deblur-nerf --scene " + Scene() + " --out " + dn +
             " --repo " + *dir_ + "/no-such-checkout --set iterations=2400");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* part : {"adapter 'deblur-nerf'", "does not exist", "github.com/limacv/Deblur-NeRF",
                           "command: ", "cpu_shim.py --device cpu", "--require torch=python3-torch",
                           "run_nerf.py --config", "--N_iters 2400 --i_testset 2400", "log: ",
                           "external/log.txt"})
    EXPECT_TRUE(Has(r.output, part)) << part << "\n" << r.output;
  // A failing command: its status, the command and the log (with its last lines).
  const std::string fail = *dir_ + "/err/fail";
  r = Wsnerf("adapter all --method standin --scene " + Scene() + " --out " + fail + " --set standin_args=--fail");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* part : {"adapter 'standin'", "exited with status 5", "command: ", "--fail", "log: ",
                           "failing on purpose"})
    EXPECT_TRUE(Has(r.output, part)) << part << "\n" << r.output;
  EXPECT_FALSE(fs::exists(fail + "/external/run.json"));
  EXPECT_FALSE(fs::exists(fail + "/results.json"));
  // Missing renders.
  const std::string none = *dir_ + "/err/none";
  r = Wsnerf("adapter all --method standin --scene " + Scene() + " --out " + none +
             " --set standin_args=--write-nothing");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* part : {"adapter 'standin'", "render of test view '000' missing", "command: ", "log: "})
    EXPECT_TRUE(Has(r.output, part)) << part << "\n" << r.output;
  EXPECT_FALSE(fs::exists(none + "/results.json"));
}

}  // namespace
}  // namespace wsnerf
