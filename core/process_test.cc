#include "core/process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "core/testing.h"

namespace wsnerf {
namespace {

TEST(ProcessTest, CapturesStandardOutputAndTheExitStatus) {
  ProcessResult r = RunCommandCapture("printf 'one\\ntwo\\n'");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.output, "one\ntwo\n");  // trailing newline kept
  r = RunCommandCapture("echo partial; exit 3");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.output, "partial\n");
}

TEST(ProcessTest, OutputIsBinarySafeAndUnbounded) {
  ProcessResult r = RunCommandCapture("printf 'a\\000b'");
  EXPECT_EQ(r.output, std::string("a\0b", 3));
  // Several times the read buffer, so the loop must keep reading until end of file.
  r = RunCommandCapture("head -c 100000 /dev/zero | tr '\\000' x");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.output, std::string(100000, 'x'));
}

TEST(ProcessTest, StandardErrorIsInheritedCapturedOrDiscarded) {
  const std::string both = "{ echo out; echo err >&2; }";
  EXPECT_EQ(RunCommandCapture(both).output, "out\n");  // "err" goes to this test's stderr
  EXPECT_EQ(RunCommandCapture(both, StderrTo::kOutput).output, "out\nerr\n");
  EXPECT_EQ(RunCommandCapture(both, StderrTo::kDiscard).output, "out\n");
  // Appended to the line, the redirection reaches its last command only ("first" goes to this
  // test's stderr).
  EXPECT_EQ(RunCommandCapture("echo first >&2; sh -c 'echo second >&2'", StderrTo::kOutput).output,
            "second\n");
}

TEST(ProcessTest, MissingProgramAndSignalsFollowTheShellConvention) {
  ProcessResult r = RunCommandCapture("wsnerf-no-such-program-xyz", StderrTo::kOutput);
  EXPECT_EQ(r.exit_code, 127);
  EXPECT_NE(r.output.find("wsnerf-no-such-program-xyz"), std::string::npos);  // the shell says so
  // The shell kills itself: 128 + SIGTERM (15), as `$?` would say.
  r = RunCommandCapture("echo before; kill -TERM $$; echo after");
  EXPECT_EQ(r.exit_code, 128 + 15);
  EXPECT_EQ(r.output, "before\n");
}

TEST(ProcessTest, RunsInTheGivenFolderAndEnvironmentAppendingToTheLog) {
  const std::string dir = testing::MakeTempDir("process_log");
  const std::string log = dir + "/log.txt";
  LaunchOptions options;
  options.argv = {"/bin/sh", "-c", "pwd; echo \"$WSNERF_PROCESS_TEST\"; cat; echo err >&2; exit 4"};
  options.cwd = dir;
  options.environment = {{"WSNERF_PROCESS_TEST", "set"}};
  options.stdin_from = StdinFrom::kNull;  // `cat` reads nothing rather than this test's input
  options.output_to = OutputTo::kAppendToLog;
  options.log_path = log;
  const std::string once = std::filesystem::canonical(dir).string() + "\nset\nerr\n";
  EXPECT_EQ(RunProcess(options).exit_code, 4);
  EXPECT_EQ(testing::ReadText(log), once);
  EXPECT_EQ(RunProcess(options).exit_code, 4);
  EXPECT_EQ(testing::ReadText(log), once + once);
  std::filesystem::remove_all(dir);
}

TEST(ProcessTest, WhatCannotStartIsThrownWithItsStage) {
  LaunchOptions options;
  options.argv = {"/no/such/program"};
  try {
    Launch(options);
    ADD_FAILURE() << "no LaunchError";
  } catch (const LaunchError& e) {
    EXPECT_EQ(e.stage(), LaunchStage::kExec);
    EXPECT_EQ(std::string(e.what()), "cannot start /no/such/program: No such file or directory");
  }
  options.argv = {"/bin/true"};
  options.cwd = "/no/such/folder";
  try {
    Launch(options);
    ADD_FAILURE() << "no LaunchError";
  } catch (const LaunchError& e) {
    EXPECT_EQ(e.stage(), LaunchStage::kChdir);
  }
  options.cwd.clear();
  options.output_to = OutputTo::kAppendToLog;
  options.log_path = "/no/such/folder/log.txt";
  try {
    Launch(options);
    ADD_FAILURE() << "no LaunchError";
  } catch (const LaunchError& e) {
    EXPECT_EQ(e.stage(), LaunchStage::kOpenLog);
  }
  // The shell-command form reports it in the exit code instead.
  EXPECT_EQ(RunCommandCapture("true").exit_code, 0);
}

// Running (not a zombie): the death signal has not reached it.
bool IsRunning(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!std::getline(stat, text)) return false;
  const size_t paren = text.rfind(')');
  return paren != std::string::npos && paren + 2 < text.size() && text[paren + 2] != 'Z';
}

// A launcher killed with SIGKILL runs no cleanup; its child must still go (PR_SET_PDEATHSIG).
TEST(ProcessTest, TheChildOfAKilledLauncherDies) {
  const std::string dir = testing::MakeTempDir("process_orphan");
  const std::string pid_file = dir + "/pid";
  std::fflush(nullptr);
  const pid_t helper = fork();
  ASSERT_GE(helper, 0);
  if (helper == 0) {  // the launcher: starts `sleep 30`, says its pid, waits to be killed
    alarm(60);        // never outlives a broken test for long
    LaunchOptions options;
    options.argv = {"/bin/sh", "-c", "exec sleep 30"};  // the adapters' form: sh execs the command
    try {
      const LaunchedProcess child = Launch(options);
      {
        std::ofstream out(pid_file + ".tmp");
        out << child.pid << "\n";
      }
      std::filesystem::rename(pid_file + ".tmp", pid_file);
    } catch (...) {
      _exit(1);  // never back into the test framework
    }
    while (true) pause();
  }
  using Clock = std::chrono::steady_clock;
  pid_t sleeper = -1;
  for (const auto end = Clock::now() + std::chrono::seconds(10);
       Clock::now() < end && sleeper < 0;) {
    std::ifstream in(pid_file);
    if (!(in >> sleeper)) {
      sleeper = -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  EXPECT_GT(sleeper, 0) << "the helper did not start sleep";
  if (sleeper > 0) {
    EXPECT_TRUE(IsRunning(sleeper));
  }
  kill(helper, SIGKILL);
  waitpid(helper, nullptr, 0);
  if (sleeper > 0) {
    bool gone = false;
    for (const auto end = Clock::now() + std::chrono::seconds(2); Clock::now() < end && !gone;) {
      gone = !IsRunning(sleeper);
      if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_TRUE(gone) << "sleep (pid " << sleeper << ") outlived its killed launcher";
    if (!gone) kill(sleeper, SIGKILL);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
