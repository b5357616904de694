#include "reports/matrix.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/testing.h"
#include "reports/runner.h"

namespace wsnerf {
namespace {

class MatrixTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("matrix");
    for (const char* s : {"scene000", "scene001"}) CreateDirectories(dir_ + "/data/motion/" + s);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  Json Valid() const {
    return Json::parse(R"({"name": "m", "preset": "tiny",
        "datasets": [{"name": "motion", "root": "data/motion"}],
        "methods": ["nerf", "bad-nerf"], "seeds": [0, 1],
        "overrides": ["iterations=5"], "method_overrides": {"bad-nerf": ["iterations=7"]}})");
  }
  std::string ErrorOf(const Json& j) const {
    try {
      ParseMatrix(j, "m.json", dir_);
    } catch (const UserError& e) {
      return e.what();
    }
    return "";
  }
  std::string dir_;
};

TEST_F(MatrixTest, ResolvesJobsInStableOrderWithRunDirectories) {
  MatrixSpec spec = ParseMatrix(Valid(), "m.json", dir_);
  std::vector<Job> jobs = ResolveJobs(spec, dir_ + "/runs");
  ASSERT_EQ(jobs.size(), 2u * 2u * 2u);
  EXPECT_EQ(jobs[0].run_dir, dir_ + "/runs/m/motion/scene000/nerf/seed0");
  EXPECT_EQ(jobs[3].run_dir, dir_ + "/runs/m/motion/scene000/bad-nerf/seed1");
  EXPECT_EQ(jobs[3].overrides, (std::vector<std::string>{"iterations=5", "iterations=7"}));
  EXPECT_EQ(jobs[4].scene, "scene001");
}

TEST_F(MatrixTest, BadMatricesNameTheProblem) {
  Json j = Valid();
  j["methds"] = j["methods"];
  EXPECT_NE(ErrorOf(j).find("unknown key(s) 'methds'"), std::string::npos);
  j = Valid();
  j["methods"] = {"no-such-method"};
  EXPECT_NE(ErrorOf(j).find("no-such-method"), std::string::npos);
  j = Valid();
  j["preset"] = "huge";
  EXPECT_NE(ErrorOf(j).find("huge"), std::string::npos);
  j = Valid();
  j["seeds"] = {-1};
  EXPECT_NE(ErrorOf(j).find("seeds"), std::string::npos);
  j = Valid();
  j["datasets"][0].erase("root");
  EXPECT_NE(ErrorOf(j).find("datasets[0]: missing required key 'root'"), std::string::npos);
  j = Valid();
  j["method_overrides"] = {{"sharp-oracle", {"iterations=1"}}};
  EXPECT_NE(ErrorOf(j).find("not in methods"), std::string::npos);
  j = Valid();
  j["datasets"][0]["root"] = "data/nowhere";
  MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  EXPECT_THROW(ResolveJobs(spec, dir_ + "/runs"), FileError);
}

TEST_F(MatrixTest, DryRunPlansAndSlurmScriptsCoverEveryJob) {
  MatrixSpec spec = ParseMatrix(Valid(), "m.json", dir_);
  RunnerOptions options;
  options.runs_root = dir_ + "/runs";
  options.dry_run = true;
  std::vector<JobStatus> plan = RunMatrix(spec, options);
  ASSERT_EQ(plan.size(), 8u);
  for (const JobStatus& s : plan) EXPECT_EQ(s.state, "planned");
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/runs/m/motion"));  // a dry run writes nothing
  options.executable = "/opt/wsnerf";
  const std::string submit = WriteSlurmScripts(spec, dir_ + "/m.json", options, SlurmOptions{});
  const std::string array = ReadFileToString(dir_ + "/runs/m/slurm/array.sbatch");
  EXPECT_NE(array.find("#SBATCH --array=0-7%16"), std::string::npos);
  EXPECT_NE(array.find("%A_%a.out"), std::string::npos);
  EXPECT_NE(array.find("--only-job \"$SLURM_ARRAY_TASK_ID\""), std::string::npos);
  EXPECT_NE(ReadFileToString(submit).find("--dependency=afterok:${array}"), std::string::npos);
  EXPECT_NE(ReadFileToString(dir_ + "/runs/m/slurm/tables.sbatch").find("tables"),
            std::string::npos);
}

}  // namespace
}  // namespace wsnerf
