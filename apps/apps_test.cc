// End-to-end checks of the wsnerf executable's command-line contract (SPEC section 9).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "core/testing.h"

namespace {

using Result = wsnerf::testing::CommandResult;

Result RunWsnerf(const std::string& args) {
  return wsnerf::testing::RunCommand(std::string(WSNERF_EXE) + " " + args);
}

// The subcommands this build must have, in the order of apps/commands.cc (SPEC section 9). The
// WSNERF_HAVE_<FOLDER> definitions are the executable's own (apps/CMakeLists.txt hands them to
// this test), so a subcommand that vanishes from the table, or one the test does not know about,
// fails HelpListsBuiltSubcommands instead of being skipped; so does a build whose definitions no
// longer reach this test (only help, version, models and quick would be expected).
std::vector<std::string> ExpectedSubcommands() {
  std::vector<std::string> names = {"help", "version"};
#ifdef WSNERF_HAVE_DATASETS
  names.insert(names.end(), {"generate", "colmap"});
#endif
#ifdef WSNERF_HAVE_METRICS
  names.push_back("niqe-fit");
#endif
#ifdef WSNERF_HAVE_NETWORKS
  names.push_back("train-deblur");
#endif
#ifdef WSNERF_HAVE_METHODS
  names.insert(names.end(), {"train", "render"});
#endif
#ifdef WSNERF_HAVE_METRICS
  names.push_back("eval");
#endif
#ifdef WSNERF_HAVE_REPORTS
  names.insert(names.end(), {"bench", "tables", "regress", "report"});
#endif
#ifdef WSNERF_HAVE_BASELINES_ADAPTERS
  names.push_back("adapter");
#endif
#ifdef WSNERF_HAVE_PLOT
  names.push_back("plot");
#endif
  names.insert(names.end(), {"models", "quick"});
  return names;
}

// The names of the "Subcommands:" section of `wsnerf help`: the first word of each line that
// starts with two spaces, up to the first blank line.
std::vector<std::string> ListedSubcommands(const std::string& help) {
  std::vector<std::string> names;
  std::istringstream in(help);
  std::string line;
  bool in_section = false;
  while (std::getline(in, line)) {
    if (line == "Subcommands:") {
      in_section = true;
      continue;
    }
    if (!in_section) continue;
    if (line.empty()) break;
    if (line.rfind("  ", 0) != 0) continue;
    std::istringstream words(line);
    std::string name;
    words >> name;
    names.push_back(name);
  }
  return names;
}

TEST(WsnerfCliTest, HelpListsBuiltSubcommands) {
  Result r = RunWsnerf("help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(ListedSubcommands(r.output), ExpectedSubcommands()) << r.output;
  EXPECT_EQ(RunWsnerf("--help").exit_code, 0);
}

TEST(WsnerfCliTest, VersionReportsLibrariesAndBlas) {
  Result r = RunWsnerf("version");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* key : {"libtorch", "BLAS", "OpenCV", "OpenImageIO", "Ceres", "colmap", "threads"})
    EXPECT_NE(r.output.find(key), std::string::npos) << key;
  EXPECT_NE(r.output.find("1.13"), std::string::npos);
  Result json = RunWsnerf("version --json");
  EXPECT_EQ(json.exit_code, 0);
  EXPECT_NE(json.output.find("\"blas\""), std::string::npos);
}

// results.json records this commit: it must be the checkout's HEAD at build time, not the one
// CMake was configured at.
TEST(WsnerfCliTest, VersionNamesTheCheckedOutCommit) {
  Result head = wsnerf::testing::RunCommand(std::string("git -C '") + WSNERF_SOURCE_DIR +
                                            "' rev-parse --short=12 HEAD");
  if (head.exit_code != 0) GTEST_SKIP() << "not a git checkout";
  const std::string commit = head.output.substr(0, 12);
  Result r = RunWsnerf("version");
  EXPECT_NE(r.output.find("(git " + commit), std::string::npos) << commit << "\n" << r.output;
}

TEST(WsnerfCliTest, MatrixProductsRunOnOpenBlasNotAtlas) {
  // Ceres' exported link line once made libtorch's sgemm_ bind to single-threaded ATLAS.
  if (!std::filesystem::exists("/usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3")) {
    GTEST_SKIP() << "OpenBLAS is not installed";
  }
  Result r = RunWsnerf("version");
  EXPECT_NE(r.output.find("openblas"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("atlas"), std::string::npos) << r.output;
}

TEST(WsnerfCliTest, QuietsThreadPoolsUnlessTheUserChose) {
  Result r = wsnerf::testing::RunCommand(
      "env -u OMP_WAIT_POLICY -u OPENBLAS_THREAD_TIMEOUT -u WSNERF_KEEP_ENV " +
      std::string(WSNERF_EXE) + " version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("OMP_WAIT_POLICY=PASSIVE OPENBLAS_THREAD_TIMEOUT=4"), std::string::npos)
      << r.output;
  Result user = wsnerf::testing::RunCommand("env -u WSNERF_KEEP_ENV OMP_WAIT_POLICY=ACTIVE " +
                                            std::string(WSNERF_EXE) + " version");
  EXPECT_NE(user.output.find("OMP_WAIT_POLICY=ACTIVE OPENBLAS_THREAD_TIMEOUT=4"),
            std::string::npos)
      << user.output;
}

TEST(WsnerfCliTest, UnknownSubcommandsAndOptionsExitTwo) {
  Result r = RunWsnerf("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("unknown subcommand 'frobnicate'"), std::string::npos);
  EXPECT_EQ(RunWsnerf("version --no-such-option").exit_code, 2);
  EXPECT_EQ(RunWsnerf("").exit_code, 2);
  EXPECT_EQ(RunWsnerf("help frobnicate").exit_code, 2);
}

TEST(WsnerfCliTest, EverySubcommandHasHelp) {
  for (const std::string& name : ExpectedSubcommands()) {
    Result r = RunWsnerf(name + " --help");
    EXPECT_EQ(r.exit_code, 0) << name;
    EXPECT_NE(r.output.find("Usage"), std::string::npos) << name << ": " << r.output;
    EXPECT_EQ(RunWsnerf(name + " --no-such-option").exit_code, 2) << name;
  }
}

// The reported bug: the array tasks of `bench --data-root DATA --slurm` lost DATA and failed
// with "dataset 'motion': folder does not exist". Run a task's command by hand, as a user would.
TEST(WsnerfCliTest, SlurmArrayTaskFindsTheDataRootFromAnotherFolder) {
  if (RunWsnerf("help").output.find("  bench ") == std::string::npos) GTEST_SKIP() << "no bench";
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("wsnerf_cli_slurm_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  for (const char* s : {"data/motion/test/scene000", "data/real/test/scene000"})
    fs::create_directories(dir / "data dir" / s);
  const std::string matrix = std::string(WSNERF_SOURCE_DIR) + "/configs/matrices/tiny.json";
  Result r = RunWsnerf("bench " + matrix + " --data-root '" + (dir / "data dir").string() +
                       "' --runs '" + (dir / "runs").string() + "' --slurm");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path slurm = dir / "runs" / "tiny" / "slurm";
  ASSERT_TRUE(fs::exists(slurm / "array.sbatch")) << r.output;
  // Task 4 of 5 (nerf on the real split), started from / without --data-root.
  r = wsnerf::testing::RunCommand("cd / && SLURM_ARRAY_TASK_ID=4 bash '" +
                                  (slurm / "array.sbatch").string() + "' --dry-run");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("5 jobs, 0 done, 1 to run"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("does not exist"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

TEST(WsnerfCliTest, ModelsRejectsAMissingFolder) {
  EXPECT_EQ(RunWsnerf("models --models /nonexistent/dir").exit_code, 2);
  Result r = RunWsnerf("models");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("lpips_alex.safetensors"), std::string::npos);
}

}  // namespace
