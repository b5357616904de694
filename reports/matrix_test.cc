#include "reports/matrix.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/testing.h"
#include "reports/result_store.h"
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
  for (const JobStatus& s : plan) EXPECT_EQ(s.state, JobState::kPlanned);
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/runs/m/motion"));  // a dry run writes nothing
  options.executable = "/opt/wsnerf";
  const std::string submit = WriteSlurmScripts(spec, dir_ + "/m.json", options, SlurmOptions{});
  const std::string array = ReadFileToString(dir_ + "/runs/m/slurm/array.sbatch");
  EXPECT_NE(array.find("#SBATCH --array=0-7%16"), std::string::npos);
  EXPECT_NE(array.find("%A_%a.out"), std::string::npos);
  EXPECT_NE(array.find("--only-job \"$SLURM_ARRAY_TASK_ID\""), std::string::npos);
  EXPECT_NE(ReadFileToString(submit).find("--dependency=afterany:${array}"), std::string::npos);
  // The aggregation job writes the tables, then (only if they succeeded) the HTML report.
  const std::string tables = ReadFileToString(dir_ + "/runs/m/slurm/tables.sbatch");
  const std::string runs = "'" + dir_ + "/runs/m'", out = "'" + dir_ + "/runs/m/tables'";
  EXPECT_NE(tables.find("'/opt/wsnerf' tables " + runs + " --out " + out + " || exit $?\n"
                        "exec '/opt/wsnerf' report " + runs + " --out " + out + "\n"),
            std::string::npos)
      << tables;
}

// The words of the array script's `exec` line, shell single quotes undone (WriteSlurmScripts
// quotes every path that way).
std::vector<std::string> ExecWords(const std::string& script) {
  const size_t at = script.find("\nexec ");
  EXPECT_NE(at, std::string::npos) << script;
  const std::string line = script.substr(at + 6, script.find('\n', at + 1) - at - 6);
  std::vector<std::string> words;
  std::string word;
  bool quoted = false, any = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '\'') {
      quoted = !quoted;
      any = true;
    } else if (c == '\\' && !quoted && i + 1 < line.size()) {
      word += line[++i];
    } else if (c == ' ' && !quoted) {
      if (any || !word.empty()) words.push_back(word);
      word.clear();
      any = false;
    } else {
      word += c;
    }
  }
  if (any || !word.empty()) words.push_back(word);
  return words;
}

std::string ValueAfter(const std::vector<std::string>& words, const std::string& flag) {
  auto it = std::find(words.begin(), words.end(), flag);
  return it == words.end() || it + 1 == words.end() ? "" : *(it + 1);
}

// The reported bug: `bench MATRIX --data-root DATA --slurm` wrote tasks that re-read MATRIX
// without DATA. A task must resolve the very jobs planned, from any working directory.
TEST_F(MatrixTest, SlurmTasksResolveTheSameJobsFromAnotherWorkingDirectory) {
  const std::string data = dir_ + "/data root's copy";  // a space and a quote: quoting matters
  for (const char* s : {"scene000", "scene001"}) CreateDirectories(data + "/motion/test/" + s);
  Json j = Valid();
  j["datasets"][0]["root"] = "motion/test";
  j["protocol"] = "blurrf";
  WriteJsonFile(dir_ + "/m.json", j);
  const MatrixSpec spec = ReadMatrixFile(dir_ + "/m.json", data);  // --data-root DATA
  RunnerOptions options;
  options.runs_root = dir_ + "/runs";
  options.executable = "/opt/wsnerf";
  options.models_dir = dir_ + "/models";
  const std::vector<Job> planned = ResolveJobs(spec, options.runs_root);
  WriteSlurmScripts(spec, dir_ + "/m.json", options, SlurmOptions{});
  const std::string array = ReadFileToString(dir_ + "/runs/m/slurm/array.sbatch");
  const std::vector<std::string> words = ExecWords(array);
  ASSERT_GE(words.size(), 3u);
  EXPECT_EQ(words[0], "/opt/wsnerf");
  EXPECT_EQ(words[1], "bench");
  const std::string task_matrix = words[2];
  EXPECT_EQ(task_matrix, dir_ + "/runs/m/slurm/matrix.json");
  EXPECT_EQ(ValueAfter(words, "--runs"), dir_ + "/runs");
  EXPECT_EQ(ValueAfter(words, "--models"), dir_ + "/models");
  EXPECT_EQ(ValueAfter(words, "--only-job"), "\"$SLURM_ARRAY_TASK_ID\"");  // bash expands it
  // The data root travels, absolute, in the frozen matrix the task reads.
  EXPECT_NE(ReadFileToString(task_matrix).find(data + "/motion/test"), std::string::npos);

  // A new scene folder after submission must not shift the array indices.
  CreateDirectories(data + "/motion/test/scene000b");
  char cwd[4096];
  ASSERT_NE(getcwd(cwd, sizeof(cwd)), nullptr);
  ASSERT_EQ(chdir("/"), 0);  // the task runs elsewhere, without --data-root
  const MatrixSpec task_spec = ReadMatrixFile(task_matrix);
  const std::vector<Job> task_jobs = ResolveJobs(task_spec, ValueAfter(words, "--runs"));
  ASSERT_EQ(chdir(cwd), 0);
  ASSERT_EQ(task_jobs.size(), planned.size());
  for (size_t i = 0; i < planned.size(); ++i) {
    EXPECT_EQ(task_jobs[i].run_dir, planned[i].run_dir) << i;
    EXPECT_EQ(task_jobs[i].scene_dir, planned[i].scene_dir) << i;
    EXPECT_EQ(task_jobs[i].method, planned[i].method) << i;
    EXPECT_EQ(task_jobs[i].seed, planned[i].seed) << i;
    EXPECT_EQ(task_jobs[i].overrides, planned[i].overrides) << i;
  }
  EXPECT_EQ(task_spec.preset, spec.preset);
  EXPECT_EQ(task_spec.protocol, "blurrf");
  EXPECT_NE(array.find("#SBATCH --array=0-7%16"), std::string::npos) << array;
}

// "method_seeds": an expensive method runs fewer seeds than the matrix's; checked, round-tripped.
TEST_F(MatrixTest, MethodSeedsReplaceTheMatrixSeedsForThatMethodOnly) {
  Json j = Valid();
  j["method_seeds"] = {{"bad-nerf", {3}}};
  const MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  const std::vector<Job> jobs = ResolveJobs(spec, dir_ + "/runs");
  ASSERT_EQ(jobs.size(), 2u * (2u + 1u));  // scenes x (nerf's 2 seeds + bad-nerf's 1)
  std::vector<std::string> bad;
  for (const Job& job : jobs)
    if (job.method == "bad-nerf") bad.push_back(job.run_dir);
  EXPECT_EQ(bad, (std::vector<std::string>{dir_ + "/runs/m/motion/scene000/bad-nerf/seed3",
                                           dir_ + "/runs/m/motion/scene001/bad-nerf/seed3"}));
  EXPECT_EQ(ParseMatrix(MatrixToJson(spec), "back.json", "/x").method_seeds.at("bad-nerf"),
            (std::vector<uint64_t>{3}));
  j["method_seeds"] = {{"sharp-oracle", {0}}};
  EXPECT_NE(ErrorOf(j).find("method_seeds names 'sharp-oracle', which is not in methods"), std::string::npos)
      << ErrorOf(j);
  j["method_seeds"] = {{"nerf", Json::array()}};
  EXPECT_NE(ErrorOf(j).find("method_seeds of 'nerf' is empty"), std::string::npos) << ErrorOf(j);
  j["method_seeds"] = {{"nerf", {-2}}};
  EXPECT_NE(ErrorOf(j).find("method_seeds.nerf: seeds must be >= 0"), std::string::npos) << ErrorOf(j);
}

TEST_F(MatrixTest, OfficialCpuMatrixRunsEachOfficialProgramOnceBesideThreeNativeSeeds) {
  const MatrixSpec spec =
      ReadMatrixFile(std::string(WSNERF_SOURCE_DIR) + "/configs/matrices/official_cpu.json", "/x");
  EXPECT_EQ(spec.seeds, (std::vector<uint64_t>{0, 1, 2}));
  for (const char* m : {"external:deblur-nerf", "external:bad-nerf"}) {
    EXPECT_EQ(spec.SeedsOf(m), (std::vector<uint64_t>{0})) << m;
    EXPECT_FALSE(spec.method_overrides.at(m).empty()) << m;
  }
  EXPECT_EQ(spec.SeedsOf("deblur-nerf"), spec.seeds);
}

// configs/matrices/reference.json (issue 26's reference matrix): 3 test scenes x 2 seeds = 6
// pairs per split, enough for the paired sign-flip test to reach 5%; test_scenes is checked and
// round-tripped (written only when given).
TEST_F(MatrixTest, ReferenceMatrixHasSixPairsPerSplitAtTheMainJobsBudget) {
  const MatrixSpec spec =
      ReadMatrixFile(std::string(WSNERF_SOURCE_DIR) + "/configs/matrices/reference.json", "/x");
  EXPECT_EQ(spec.test_scenes, 3);
  EXPECT_EQ(spec.seeds.size() * static_cast<size_t>(spec.test_scenes), 6u);
  EXPECT_EQ(spec.methods.size(), 9u);
  ASSERT_EQ(spec.datasets.size(), 2u);
  EXPECT_EQ(spec.datasets[0].name, "motion");
  EXPECT_EQ(spec.datasets[1].name, "defocus");
  EXPECT_EQ(ParseMatrix(MatrixToJson(spec), "back.json", "/x").test_scenes, 3);
  EXPECT_FALSE(MatrixToJson(ParseMatrix(Valid(), "m.json", dir_)).contains("test_scenes"));
  Json bad = Valid();
  bad["test_scenes"] = -1;
  EXPECT_NE(ErrorOf(bad).find("test_scenes must be >= 0"), std::string::npos) << ErrorOf(bad);
}

TEST_F(MatrixTest, MatrixJsonRoundTrips) {
  MatrixSpec spec = ParseMatrix(Valid(), "m.json", dir_);
  spec.datasets[0].methods = {"nerf"};
  spec.datasets[0].scenes = {"scene001"};
  const MatrixSpec back = ParseMatrix(MatrixToJson(spec), "back.json", "/elsewhere");
  EXPECT_EQ(MatrixToJson(back), MatrixToJson(spec));
  EXPECT_EQ(back.datasets[0].root, dir_ + "/data/motion");  // absolute roots stay
  EXPECT_EQ(back.method_overrides.at("bad-nerf"), (std::vector<std::string>{"iterations=7"}));
}

// "poses": "given" (default) | "colmap": validated with the file and key named, kept by
// MatrixToJson (written only when not the default) and FreezeMatrix, carried by every job.
TEST_F(MatrixTest, DatasetPosesAreParsedValidatedRoundTrippedAndFrozen) {
  Json j = Valid();
  j["datasets"].push_back({{"name", "real"}, {"root", "data/motion"}, {"poses", "colmap"}});
  const MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  ASSERT_EQ(spec.datasets.size(), 2u);
  EXPECT_EQ(spec.datasets[0].poses, PosesSource::kGiven);
  EXPECT_EQ(spec.datasets[1].poses, PosesSource::kColmap);
  const Json written = MatrixToJson(spec);
  EXPECT_FALSE(written["datasets"][0].contains("poses"));
  EXPECT_EQ(written["datasets"][1]["poses"], "colmap");
  const MatrixSpec back = ParseMatrix(written, "back.json", "/elsewhere");
  EXPECT_EQ(back.datasets[1].poses, PosesSource::kColmap);
  EXPECT_EQ(MatrixToJson(back), written);
  const MatrixSpec frozen = FreezeMatrix(spec);
  EXPECT_EQ(frozen.datasets[0].poses, PosesSource::kGiven);
  EXPECT_EQ(frozen.datasets[1].poses, PosesSource::kColmap);
  EXPECT_EQ(ParseMatrix(MatrixToJson(frozen), "frozen.json", "").datasets[1].poses, PosesSource::kColmap);
  const std::vector<Job> jobs = ResolveJobs(spec, dir_ + "/runs");
  ASSERT_EQ(jobs.size(), 16u);
  EXPECT_EQ(jobs[0].poses, PosesSource::kGiven);
  EXPECT_EQ(jobs[8].dataset, "real");
  EXPECT_EQ(jobs[8].poses, PosesSource::kColmap);
  EXPECT_EQ(jobs[8].scene_dir, dir_ + "/data/motion/scene000");  // the runner swaps it in

  Json bad = Valid();
  bad["datasets"][0]["poses"] = "colmap-ish";
  EXPECT_NE(ErrorOf(bad).find("m.json.datasets[0].poses: unknown name 'colmap-ish' (known: given, colmap)"), std::string::npos)
      << ErrorOf(bad);
  EXPECT_NE(ErrorOf(bad).find("'colmap-ish'"), std::string::npos);
  bad["datasets"][0]["poses"] = true;
  EXPECT_NE(ErrorOf(bad).find("poses"), std::string::npos) << ErrorOf(bad);
  bad["datasets"][0].erase("poses");
  bad["datasets"][0]["pose"] = "colmap";  // a typo is an unknown key, not a silent default
  EXPECT_NE(ErrorOf(bad).find("unknown key(s) 'pose'"), std::string::npos) << ErrorOf(bad);
  EXPECT_THROW(ParsePosesSource("estimated", "x"), UserError);
  EXPECT_EQ(ParsePosesSource(PosesSourceName(PosesSource::kColmap), "x"), PosesSource::kColmap);
}

// A dataset's "set" reaches its jobs only, after the matrix-wide overrides and before the
// method's; MatrixToJson keeps it (written only when given).
TEST_F(MatrixTest, DatasetOverridesReachOnlyItsJobsInOrder) {
  Json j = Valid();
  j["datasets"].push_back({{"name", "real"}, {"root", "data/motion"},
                           {"set", {"evaluation.niqe_block_size=32"}}});
  const MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  const Json written = MatrixToJson(spec);
  EXPECT_FALSE(written["datasets"][0].contains("set"));
  EXPECT_EQ(written["datasets"][1]["set"], Json({"evaluation.niqe_block_size=32"}));
  EXPECT_EQ(MatrixToJson(ParseMatrix(written, "back.json", "")), written);
  for (const Job& job : ResolveJobs(spec, dir_ + "/runs")) {
    std::vector<std::string> expected = {"iterations=5"};
    if (job.dataset == "real") expected.push_back("evaluation.niqe_block_size=32");
    if (job.method == "bad-nerf") expected.push_back("iterations=7");
    EXPECT_EQ(job.overrides, expected) << job.dataset << " " << job.method;
  }
  Json bad = Valid();
  bad["datasets"][0]["set"] = "evaluation.niqe_block_size=32";
  EXPECT_NE(ErrorOf(bad).find("set"), std::string::npos) << ErrorOf(bad);
}

// A dry run of a "poses": "colmap" dataset looks the cache up and runs nothing; scene folders
// that cannot be read (here: empty) fail their jobs with the reason, and nothing is written.
TEST_F(MatrixTest, DryRunOfColmapPosesRunsNothingAndNamesUnreadableScenes) {
  Json j = Valid();
  j["datasets"][0]["poses"] = "colmap";
  const MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  RunnerOptions options;
  options.runs_root = dir_ + "/runs";
  options.dry_run = true;
  const std::vector<JobStatus> plan = RunMatrix(spec, options);
  ASSERT_EQ(plan.size(), 8u);
  for (const JobStatus& s : plan) {
    EXPECT_EQ(s.state, JobState::kFailed);
    EXPECT_NE(s.message.find("colmap: the scene cannot be read"), std::string::npos) << s.message;
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/runs"));
}

// A job whose process fails leaves failed.json with the last line of its log, for the tables;
// the job attempted again loses it.
TEST_F(MatrixTest, FailedJobsLeaveFailedJsonUntilTheyRunAgain) {
  Json j = Valid();
  j["seeds"] = {0};
  j["datasets"][0]["scenes"] = {"scene000"};
  const MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  WriteFileAtomic(dir_ + "/fail.sh", "#!/bin/sh\necho 'error: the trainer broke' >&2\nexit 3\n");
  WriteFileAtomic(dir_ + "/ok.sh", "#!/bin/sh\nexit 0\n");
  for (const char* f : {"/fail.sh", "/ok.sh"})
    std::filesystem::permissions(dir_ + f, std::filesystem::perms::owner_all);
  RunnerOptions options;
  options.runs_root = dir_ + "/runs";
  options.executable = dir_ + "/fail.sh";
  options.progress_interval_s = 1e9;
  std::vector<JobStatus> statuses = RunMatrix(spec, options);
  ASSERT_EQ(statuses.size(), 2u);
  EXPECT_EQ(statuses[0].state, JobState::kFailed);
  std::vector<FailedRun> failures = CollectFailures(dir_ + "/runs/m");
  ASSERT_EQ(failures.size(), 2u);
  EXPECT_EQ(failures[0].stage, "train");
  EXPECT_EQ(failures[0].method, "bad-nerf");
  EXPECT_EQ(failures[0].error.rfind("error: the trainer broke (exit code 3; see ", 0), 0u) << failures[0].error;
  options.executable = dir_ + "/ok.sh";  // exits 0 (and writes nothing: the job stays to do)
  statuses = RunMatrix(spec, options);
  EXPECT_EQ(statuses[0].state, JobState::kRan);
  EXPECT_TRUE(CollectFailures(dir_ + "/runs/m").empty());
}

#ifdef WSNERF_HAVE_ADAPTERS
// external:<name> entries: checked against baselines_adapters/<name>.json, their options kept
// through MatrixToJson, their run directories one folder level (external+<name>), and the
// runner plans `wsnerf adapter all` for them (a dry run resolves their config without a repo).
TEST_F(MatrixTest, ExternalMethodsAreCheckedKeptAndPlanned) {
  Json j = Valid();
  j["methods"] = Json::array({"nerf", "external:standin"});
  j.erase("method_overrides");
  j["external"] = Json::parse(R"({"standin": {"python": "python3", "repo": "checkouts/standin",
                                              "set": ["k=2"]}})");
  const MatrixSpec spec = ParseMatrix(j, "m.json", dir_);
  ASSERT_EQ(spec.external.count("external:standin"), 1u);
  const ExternalMethodOptions& o = spec.external.at("external:standin");
  EXPECT_EQ(o.python, "python3");
  EXPECT_EQ(o.repo, dir_ + "/checkouts/standin");  // relative to the matrix's base folder
  EXPECT_EQ(o.sets, std::vector<std::string>{"k=2"});
  const MatrixSpec again = ParseMatrix(MatrixToJson(spec), "again", "");
  EXPECT_EQ(again.external, spec.external);
  const std::vector<Job> jobs = ResolveJobs(spec, dir_ + "/runs");
  ASSERT_EQ(jobs.size(), 8u);
  EXPECT_EQ(jobs[2].method, "external:standin");
  EXPECT_EQ(jobs[2].run_dir, dir_ + "/runs/m/motion/scene000/external+standin/seed0");
  RunnerOptions options;
  options.runs_root = dir_ + "/runs";
  options.dry_run = true;
  const std::vector<JobStatus> plan = RunMatrix(spec, options);
  ASSERT_EQ(plan.size(), 8u);
  EXPECT_EQ(plan[2].state, JobState::kPlanned);

  Json unknown = Valid();
  unknown["methods"] = Json::array({"external:no-such-method"});
  EXPECT_NE(ErrorOf(unknown).find("unknown external method 'no-such-method'"), std::string::npos)
      << ErrorOf(unknown);
  Json unused = Valid();
  unused["external"] = Json::parse(R"({"external:standin": {"python": "python3"}})");
  EXPECT_NE(ErrorOf(unused).find("which no dataset runs"), std::string::npos) << ErrorOf(unused);
  Json typo = j;
  typo["external"]["standin"]["pyhton"] = "x";
  EXPECT_NE(ErrorOf(typo).find("pyhton"), std::string::npos) << ErrorOf(typo);
}
#endif

}  // namespace
}  // namespace wsnerf
