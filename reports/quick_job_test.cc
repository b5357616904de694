#include "reports/quick_job.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/json_config.h"
#include "core/testing.h"
#include "methods/method_registry.h"
#include "reports/real_split_niqe.h"

namespace wsnerf {
namespace {

bool Has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

TEST(QuickJobTest, EmbeddedMatrixTakesThePresetAndEstimatesTheRealSplitsPoses) {
  const MatrixSpec spec = QuickMatrix("tiny", "/nonexistent/out");
  EXPECT_EQ(spec.name, "tiny");
  EXPECT_EQ(spec.preset, "tiny");
  EXPECT_TRUE(Has(spec.methods, "ws-nerf"));
  EXPECT_TRUE(Has(spec.methods, "nerf"));
  ASSERT_EQ(spec.datasets.size(), 2u);
  EXPECT_EQ(spec.datasets[0].name, "motion");
  EXPECT_EQ(spec.datasets[1].name, "real");
  EXPECT_EQ(spec.datasets[1].poses, PosesSource::kColmap);
  EXPECT_EQ(spec.datasets[1].methods, std::vector<std::string>{"nerf"});
  EXPECT_EQ(QuickMatrix("quick", "/x").preset, "quick");
}

TEST(QuickJobTest, EmbeddedMatrixRunsEveryNativeMethodForTablesOneAndTwo) {
  // Table I needs every method, Table II ws-nerf's three ablations: a method added to the
  // registry and forgotten here fails this test.
  const MatrixSpec spec = QuickMatrix("quick", "/x");
  for (const MethodInfo& method : Methods()) {
    EXPECT_TRUE(Has(spec.methods, method.name)) << method.name;
  }
  EXPECT_EQ(spec.methods.size(), Methods().size());
}

TEST(QuickJobTest, TheQuickPresetRunsWithTheBudgetOverridesAndTheMatrixFilesAgree) {
  EXPECT_EQ(QuickMatrix("quick", "/x").overrides, QuickBudgetOverrides());
  EXPECT_TRUE(QuickMatrix("tiny", "/x").overrides.empty());
  // quick_table2.json and full.json extend the main job's runs (same matrix name, so its done
  // cells are kept): with other overrides their seed-0 cells would be another configuration in
  // the same run folders.
  // Every ws-nerf method of them carries the job's reward crop, and nothing else has overrides.
  auto expect_job_method_overrides = [](const MatrixSpec& spec, const std::string& what) {
    for (const std::string& m : spec.methods) {
      if (m.rfind("ws-nerf", 0) == 0) {
        ASSERT_EQ(spec.method_overrides.count(m), 1u) << what << " " << m;
        EXPECT_EQ(spec.method_overrides.at(m), QuickWsNerfOverrides()) << what << " " << m;
      } else {
        EXPECT_EQ(spec.method_overrides.count(m), 0u) << what << " " << m;
      }
    }
  };
  expect_job_method_overrides(QuickMatrix("quick", "/x"), "embedded");
  EXPECT_TRUE(QuickMatrix("tiny", "/x").method_overrides.empty());
  for (const char* file : {"quick_table2.json", "full.json"}) {
    const MatrixSpec spec =
        ReadMatrixFile(std::string(WSNERF_SOURCE_DIR) + "/configs/matrices/" + file, "/x");
    EXPECT_EQ(spec.name, "quick") << file;
    EXPECT_EQ(spec.preset, "quick") << file;
    EXPECT_EQ(spec.overrides, QuickBudgetOverrides()) << file;
    expect_job_method_overrides(spec, file);
  }
  // reference.json is the main job's configuration on 3 scenes x 2 seeds (its own --out).
  const MatrixSpec reference = ReadMatrixFile(
      std::string(WSNERF_SOURCE_DIR) + "/configs/matrices/reference.json", "/x");
  EXPECT_EQ(reference.preset, "quick");
  EXPECT_EQ(reference.overrides, QuickBudgetOverrides());
  expect_job_method_overrides(reference, "reference.json");
  // quick_preset.json reproduces the README's seed tables at the preset itself: another name,
  // or its runs would supersede the main job's.
  const MatrixSpec preset = ReadMatrixFile(
      std::string(WSNERF_SOURCE_DIR) + "/configs/matrices/quick_preset.json", "/x");
  EXPECT_NE(preset.name, "quick");
  EXPECT_EQ(preset.preset, "quick");
  EXPECT_TRUE(preset.overrides.empty());
}

TEST(QuickJobTest, ExecutorMethodsAreTheGuidedOnes) {
  for (const char* m : {"deepdeblurrf", "ws-nerf", "ws-nerf/no-mamba", "ws-nerf/no-fusion"}) {
    EXPECT_TRUE(NeedsExecutors(m)) << m;
  }
  for (const char* m : {"nerf", "bad-nerf", "deblur-nerf", "sharp-oracle", "external:ws"}) {
    EXPECT_FALSE(NeedsExecutors(m)) << m;
  }
}

MatrixSpec TwoDatasets() {
  MatrixSpec spec;
  spec.methods = {"nerf", "ws-nerf", "bad-nerf", "deepdeblurrf"};
  MatrixDataset all, guided_only, mixed;
  all.name = "motion";
  guided_only.name = "defocus";
  guided_only.methods = {"ws-nerf/no-mamba"};
  mixed.name = "real";
  mixed.methods = {"nerf", "ws-nerf/no-fusion"};
  spec.datasets = {all, guided_only, mixed};
  return spec;
}

TEST(QuickJobTest, AMethodTheBuildCannotRunStopsTheJobNamingIt) {
  MatrixSpec spec = TwoDatasets();
  EXPECT_NO_THROW(CheckMatrixMethodsRun(spec));
  spec.datasets[1].methods.push_back("ws-nerf/no-such-part");
  try {
    CheckMatrixMethodsRun(spec);
    FAIL() << "an unknown method must stop the job";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("'ws-nerf/no-such-part'"), std::string::npos) << e.what();
  }
}

TEST(QuickJobTest, ExecutorsReachEveryGuidedMethodIncludingDatasetOnlyOnes) {
  MatrixSpec spec = TwoDatasets();
  UseExecutors("/exec", &spec);
  const std::string expected = "method_options.executors=/exec";
  for (const char* m : {"ws-nerf", "deepdeblurrf", "ws-nerf/no-mamba", "ws-nerf/no-fusion"}) {
    ASSERT_EQ(spec.method_overrides.count(m), 1u) << m;
    EXPECT_EQ(spec.method_overrides[m], std::vector<std::string>{expected}) << m;
  }
  EXPECT_EQ(spec.method_overrides.count("nerf"), 0u);
  EXPECT_EQ(spec.method_overrides.count("bad-nerf"), 0u);
}

TEST(QuickJobTest, TheRealSplitScoresWithTheGivenNiqeModelUnlessItNamesOne) {
  MatrixSpec spec = TwoDatasets();  // motion, defocus, real
  MatrixDataset own = spec.datasets.back();
  own.overrides = {"evaluation.niqe_model=/mine.json"};
  spec.datasets.push_back(own);
  RealSplitNiqe niqe;
  niqe.model_path = "/data/niqe/real_split_b32.json";
  niqe.block_size = 32;
  UseRealSplitNiqe(niqe, &spec);
  ASSERT_EQ(spec.datasets.size(), 4u);
  EXPECT_TRUE(spec.datasets[0].overrides.empty());
  EXPECT_TRUE(spec.datasets[1].overrides.empty());
  EXPECT_EQ(spec.datasets[2].overrides,
            (std::vector<std::string>{"evaluation.niqe_model=/data/niqe/real_split_b32.json",
                                      "evaluation.niqe_block_size=32"}));
  EXPECT_EQ(spec.datasets[3].overrides,
            std::vector<std::string>{"evaluation.niqe_model=/mine.json"});
  RealSplitNiqe none;  // data without a real-like split: nothing changes
  MatrixSpec untouched = TwoDatasets();
  UseRealSplitNiqe(none, &untouched);
  EXPECT_TRUE(untouched.datasets[2].overrides.empty());
}

TEST(QuickJobTest, GeneratedDataIsKeptOnlyForTheSamePresetAndSeed) {
  const std::string dir = testing::MakeTempDir("quick_job_data");
  EXPECT_FALSE(GeneratedDataMatches(dir, "quick", 0));  // no generator.json
  // Data from before the real-like split's sharp views (no real_scale) is generated again.
  WriteJsonFile(dir + "/generator.json", Json{{"seed", 3}, {"preset", {{"name", "quick"}}}});
  EXPECT_FALSE(GeneratedDataMatches(dir, "quick", 3));
  WriteJsonFile(dir + "/generator.json",
                Json{{"seed", 3}, {"preset", {{"name", "quick"}, {"real_scale", 1}, {"test_scenes", 1}}}});
  EXPECT_TRUE(GeneratedDataMatches(dir, "quick", 3));
  EXPECT_TRUE(GeneratedDataMatches(dir, "quick", 3, 1));
  EXPECT_FALSE(GeneratedDataMatches(dir, "quick", 3, 3));  // a matrix that needs 3 test scenes
  EXPECT_FALSE(GeneratedDataMatches(dir, "quick", 0));
  EXPECT_FALSE(GeneratedDataMatches(dir, "tiny", 3));
  WriteJsonFile(dir + "/generator.json",
                Json{{"seed", 3}, {"preset", {{"name", "quick"}, {"real_scale", 1}, {"test_scenes", 3}}}});
  EXPECT_TRUE(GeneratedDataMatches(dir, "quick", 3, 3));
  EXPECT_FALSE(GeneratedDataMatches(dir, "quick", 3));
  WriteJsonFile(dir + "/generator.json", Json{{"seed", 3}, {"preset", "quick"}});
  EXPECT_FALSE(GeneratedDataMatches(dir, "quick", 3));  // not the generator's layout: regenerate
  std::filesystem::remove_all(dir);
}

TEST(QuickJobTest, OptionsAreChecked) {
  QuickJobOptions options;
  EXPECT_NO_THROW(options.Check());
  options.preset = "paper";
  EXPECT_THROW(options.Check(), UserError);
  options.preset = "tiny";
  options.jobs = 0;
  EXPECT_THROW(options.Check(), UserError);
  options.jobs = 1;
  options.out_dir = "";
  EXPECT_THROW(options.Check(), UserError);
}

}  // namespace
}  // namespace wsnerf
