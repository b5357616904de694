// End to end (SPEC section 8, "killing it and starting again loses nothing and redoes nothing
// that finished"): `wsnerf bench` on a three-job matrix is killed with SIGKILL in the middle of
// its second job: the runner alone (`kill -9 PID`), whose `wsnerf train` child must then die too
// rather than train on unseen, then its whole process group (what a Ctrl-C or a scheduler
// reaches). Then:
//   * the finished job's results.json is untouched, the interrupted job has none;
//   * truncated results.json files (a half-written file, had the writes not been atomic), one
//     in the interrupted job and one in a job that had not started, each holding its job's
//     correct config_hash, are not taken as done: `--dry-run` and the rerun count 1 job done;
//   * the rerun redoes nothing that finished, resumes the interrupted job from its checkpoint
//     ("resuming from ... at step N" in its log, training.resumed_from = N in results.json),
//     trains the other from scratch, and leaves telemetry that parses line by line (a line torn
//     by the kill is dropped) with no step repeated;
//   * resuming is bit-identical: the resumed job ends with the PSNR, the render hashes and the
//     per-step losses of an uninterrupted run of the same job (and the other job with its
//     uninterrupted run's PSNR and renders).
// About 60 s on 2 cores (tiny preset, 120 + 20 + 10 iterations).

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/json_config.h"
#include "core/testing.h"

extern char** environ;

namespace wsnerf {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using testing::Wsnerf;
using testing::ReadText;
void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// Starts WSNERF_EXE with `args` as the leader of a new process group (its children, the jobs,
// join it), stdout and stderr to `log`. Returns the pid, which is also the group id.
pid_t SpawnInOwnGroup(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> all = {WSNERF_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, all[0].c_str(), &actions, &attr, argv.data(), environ);
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

// Reaps what is left of the process group `pgid` (this process being a subreaper, orphans of
// the group come here); true once none of it remains, false after `seconds`.
bool GroupGone(pid_t pgid, double seconds) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  while (true) {
    int status = 0;
    while (waitpid(-pgid, &status, WNOHANG) > 0) {
    }
    if (kill(-pgid, 0) != 0 && errno == ESRCH) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// The training records of a telemetry file (those with a loss), by step; fails the test on a
// line that is not JSON or a step that repeats or goes back.
std::map<int64_t, double> TrainingLosses(const std::string& path) {
  std::map<int64_t, double> losses;
  std::ifstream in(path);
  std::string line;
  int number = 0;
  int64_t last = -1;
  while (std::getline(in, line)) {
    ++number;
    const Json record = Json::parse(line, nullptr, /*allow_exceptions=*/false);
    EXPECT_TRUE(record.is_object()) << path << " line " << number << ": " << line;
    if (!record.is_object() || !record.contains("loss") || !record.contains("step")) continue;
    const int64_t step = record["step"].get<int64_t>();
    EXPECT_GT(step, last) << path << " line " << number;
    last = step;
    losses[step] = record["loss"].get<double>();
  }
  return losses;
}

TEST(KillResumeE2eTest, KilledBenchRedoesNothingFinishedAndResumesTheInterruptedJob) {
  const std::string dir = testing::MakeTempDir("kill_resume_e2e");
  auto r = Wsnerf("generate --preset tiny --split motion --train-scenes 0 --no-preview --quiet "
                  "--out " + dir + "/data");
  ASSERT_EQ(r.exit_code, 0) << r.output;

  // Jobs in ResolveJobs order: A = sharp-oracle (short, done before the kill), B = nerf (killed
  // after its first checkpoint, at step 20 of 120), C = bad-nerf (not started at the kill).
  const int kIterationsB = 120, kCheckpointEvery = 20;
  Json matrix = {
      {"name", "kr"},
      {"preset", "tiny"},
      {"datasets", {{{"name", "motion"}, {"root", "motion/test"}}}},
      {"methods", {"sharp-oracle", "nerf", "bad-nerf"}},
      {"seeds", {0}},
      {"overrides",
       {"iterations=" + std::to_string(kIterationsB),
        "checkpoint_every=" + std::to_string(kCheckpointEvery)}},
      {"method_overrides",
       {{"sharp-oracle", {"iterations=20"}}, {"bad-nerf", {"iterations=10"}}}}};
  WriteJsonFile(dir + "/kr.json", matrix);
  // The uninterrupted reference of B and C: the same jobs (config hashes do not depend on the
  // runs folder), in another runs folder.
  matrix["methods"] = {"nerf", "bad-nerf"};
  matrix["method_overrides"].erase("sharp-oracle");
  WriteJsonFile(dir + "/reference.json", matrix);
  const std::string common = " --data-root " + dir + "/data --threads-per-job 2";
  r = Wsnerf("bench " + dir + "/reference.json --runs " + dir + "/reference" + common);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string ref = dir + "/reference/kr/motion/scene000";
  const Json ref_b = ReadJsonFile(ref + "/nerf/seed0/results.json");
  const Json ref_c = ReadJsonFile(ref + "/bad-nerf/seed0/results.json");

  const std::string runs = dir + "/runs";
  const std::string base = runs + "/kr/motion/scene000";
  const std::string a = base + "/sharp-oracle/seed0", b = base + "/nerf/seed0",
                    c = base + "/bad-nerf/seed0";
  const std::vector<std::string> bench = {"bench", dir + "/kr.json", "--data-root", dir + "/data",
                                          "--runs", runs, "--threads-per-job", "2"};
  // Orphans of the killed group (the job, once the runner is gone) are reparented to this
  // process, which reaps them: so "the group is gone" can be checked without relying on init.
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0) << std::strerror(errno);
  const pid_t pgid = SpawnInOwnGroup(bench, dir + "/bench1.log");
  ASSERT_GT(pgid, 0);
  const auto deadline = Clock::now() + std::chrono::seconds(240);
  bool ready = false, exited = false;
  while (Clock::now() < deadline) {
    ready = fs::exists(a + "/results.json") && fs::exists(b + "/checkpoints/latest.pt");
    int status = 0;
    exited = waitpid(pgid, &status, WNOHANG) == pgid;
    if (ready || exited) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // SIGKILL to the runner alone (`kill -9 PID`, the OOM killer): its job must not train on
  // unseen (a rerun would start it a second time in the same folder); then to the whole group,
  // as a Ctrl-C or a scheduler reaches it (and to clean up whatever is left).
  if (!exited) {
    kill(pgid, SIGKILL);
    int status = 0;
    waitpid(pgid, &status, 0);
    EXPECT_TRUE(GroupGone(pgid, 5)) << "the job outlived its killed runner";
  }
  kill(-pgid, SIGKILL);
  ASSERT_TRUE(GroupGone(pgid, 30)) << "processes of the killed bench remain";
  ASSERT_FALSE(exited) << "bench ended before it was killed:\n" << ReadText(dir + "/bench1.log");
  ASSERT_TRUE(ready) << "no checkpoint of job B in time:\n" << ReadText(dir + "/bench1.log");
  ASSERT_FALSE(fs::exists(b + "/results.json"))
      << "job B finished before the kill (the machine was faster than this test assumes)";
  ASSERT_FALSE(fs::exists(c)) << "job C started before the kill";
  const std::string a_results = ReadText(a + "/results.json");
  const fs::file_time_type a_mtime = fs::last_write_time(a + "/results.json");
  EXPECT_TRUE(ReadJsonFile(a + "/results.json").is_object());

  // Half-written results files holding the right config hashes: not done.
  for (const auto& [run_dir, method] : {std::pair{b, "nerf"}, std::pair{c, "bad-nerf"}}) {
    const std::string full = ReadText(ref + "/" + method + "/seed0/results.json");
    const std::string half = full.substr(0, full.size() / 2);
    const std::string hash = ReadJsonFile(ref + "/" + method + "/seed0/results.json")["config_hash"];
    ASSERT_NE(half.find(hash), std::string::npos) << "the truncated file should hold the hash";
    fs::create_directories(run_dir);
    WriteText(run_dir + "/results.json", half);
  }
  r = Wsnerf("bench " + dir + "/kr.json --data-root " + dir + "/data --runs " + runs + " --dry-run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 jobs, 1 done, 2 to run"), std::string::npos) << r.output;

  // The rerun: only B (resumed) and C (from scratch).
  r = Wsnerf("bench " + dir + "/kr.json --runs " + runs + common);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 jobs, 1 done, 2 to run"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("start  " + a), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("start  " + b), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("start  " + c), std::string::npos) << r.output;
  EXPECT_EQ(ReadText(a + "/results.json"), a_results);
  EXPECT_EQ(fs::last_write_time(a + "/results.json"), a_mtime);

  const Json res_b = ReadJsonFile(b + "/results.json");
  const int64_t resumed = res_b["training"]["resumed_from"].get<int64_t>();
  EXPECT_GE(resumed, kCheckpointEvery);
  EXPECT_LT(resumed, kIterationsB);
  EXPECT_EQ(resumed % kCheckpointEvery, 0);
  EXPECT_EQ(res_b["training"]["iterations"], kIterationsB);
  const std::string log_b = ReadText(b + "/log.txt");
  EXPECT_NE(log_b.find("resuming from " + b + "/checkpoints/latest.pt at step " +
                       std::to_string(resumed)),
            std::string::npos)
      << log_b;
  const Json res_c = ReadJsonFile(c + "/results.json");
  EXPECT_EQ(res_c["training"]["resumed_from"], -1);

  // Bit-identical to the uninterrupted runs.
  for (const auto& [got, want] : {std::pair{&res_b, &ref_b}, std::pair{&res_c, &ref_c}}) {
    EXPECT_EQ((*got)["config_hash"], (*want)["config_hash"]);
    EXPECT_EQ((*got)["mean"]["psnr"].get<double>(), (*want)["mean"]["psnr"].get<double>())
        << (*got)["method"];
    EXPECT_EQ((*got)["sha256"]["renders"], (*want)["sha256"]["renders"]) << (*got)["method"];
  }
  const std::map<int64_t, double> losses = TrainingLosses(b + "/telemetry.jsonl");
  const std::map<int64_t, double> ref_losses = TrainingLosses(ref + "/nerf/seed0/telemetry.jsonl");
  EXPECT_EQ(losses.size(), ref_losses.size());
  EXPECT_EQ(losses, ref_losses);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
