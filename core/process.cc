#include "core/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

extern char** environ;

namespace wsnerf {
namespace {

// What the child sends back through a close-on-exec pipe when it cannot exec: an empty read
// means the exec succeeded.
struct ChildFailure {
  LaunchStage stage;
  int error;
};

void CloseIfOpen(int* fd) {
  if (*fd >= 0) ::close(*fd);
  *fd = -1;
}

[[noreturn]] void ThrowLaunchError(const LaunchOptions& options, LaunchStage stage, int error) {
  throw LaunchError("cannot start " + options.argv[0] + ": " + std::strerror(error), stage);
}

// "NAME=value" strings: this process's environment with options.environment applied. Built
// before fork, since setenv in the child of a multithreaded process is not safe.
std::vector<std::string> ChildEnvironment(const LaunchOptions& options) {
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry = *e;
    bool replaced = false;
    for (const auto& [name, value] : options.environment)
      replaced = replaced || entry.compare(0, name.size() + 1, name + "=") == 0;
    if (!replaced) env.push_back(entry);
  }
  for (const auto& [name, value] : options.environment) env.push_back(name + "=" + value);
  return env;
}

[[noreturn]] void ReportAndExit(int report_fd, LaunchStage stage) {
  const ChildFailure failure{stage, errno};
  (void)!::write(report_fd, &failure, sizeof(failure));
  ::_exit(127);
}

// The child between fork and exec: async-signal-safe calls only (the parent may have threads
// holding locks, malloc's included).
[[noreturn]] void ExecChild(const LaunchOptions& options, char* const* argv, char* const* envp,
                            pid_t parent, int report_fd, int output_fd) {
  auto fail = [report_fd](LaunchStage stage) { ReportAndExit(report_fd, stage); };
  if (::prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) fail(LaunchStage::kDeathSignal);
  // The parent died before prctl took effect: no signal will come, so go now.
  if (::getppid() != parent) ::_exit(127);
  if (options.output_to == OutputTo::kCapture) {
    // dup2 onto itself keeps close-on-exec (the pipe got descriptor 1 when ours was closed).
    if (output_fd == 1 && ::fcntl(1, F_SETFD, 0) != 0) fail(LaunchStage::kPipe);
    if (output_fd != 1 && ::dup2(output_fd, 1) < 0) fail(LaunchStage::kPipe);
  }
  if (options.output_to == OutputTo::kAppendToLog) {
    const int fd = ::open(options.log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd < 0 || ::dup2(fd, 1) < 0 || ::dup2(fd, 2) < 0) fail(LaunchStage::kOpenLog);
    if (fd > 2) ::close(fd);
  }
  if (options.stdin_from == StdinFrom::kClosed) ::close(0);
  if (options.stdin_from == StdinFrom::kNull) {
    const int fd = ::open("/dev/null", O_RDONLY);
    if (fd > 0) {
      ::dup2(fd, 0);
      ::close(fd);
    }
  }
  if (!options.cwd.empty() && ::chdir(options.cwd.c_str()) != 0) fail(LaunchStage::kChdir);
  if (envp != nullptr) {
    ::execve(argv[0], argv, envp);
  } else {
    ::execv(argv[0], argv);
  }
  ReportAndExit(report_fd, LaunchStage::kExec);
}

}  // namespace

LaunchedProcess Launch(const LaunchOptions& options) {
  WSNERF_CHECK(!options.argv.empty(), "Launch: no program");
  WSNERF_CHECK(options.output_to != OutputTo::kAppendToLog || !options.log_path.empty(),
               "Launch: no log file for ", options.argv[0]);
  std::vector<char*> argv;
  for (const std::string& a : options.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<std::string> env_strings;
  std::vector<char*> envp;
  if (!options.environment.empty()) {
    env_strings = ChildEnvironment(options);
    for (std::string& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
  }
  int report[2] = {-1, -1};
  int output[2] = {-1, -1};
  if (::pipe2(report, O_CLOEXEC) != 0) ThrowLaunchError(options, LaunchStage::kPipe, errno);
  if (options.output_to == OutputTo::kCapture && ::pipe2(output, O_CLOEXEC) != 0) {
    const int error = errno;
    CloseIfOpen(&report[0]);
    CloseIfOpen(&report[1]);
    ThrowLaunchError(options, LaunchStage::kPipe, error);
  }
  // What this process has buffered goes first, not after the output of the child it shares with.
  std::fflush(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ExecChild(options, argv.data(), envp.empty() ? nullptr : envp.data(), parent, report[1],
              output[1]);
  }
  const int fork_error = errno;
  CloseIfOpen(&report[1]);
  CloseIfOpen(&output[1]);
  ChildFailure failure{};
  ssize_t n = 0;
  if (pid > 0) {
    do {
      n = ::read(report[0], &failure, sizeof(failure));
    } while (n < 0 && errno == EINTR);
  }
  CloseIfOpen(&report[0]);
  if (pid < 0 || n == static_cast<ssize_t>(sizeof(failure))) {
    CloseIfOpen(&output[0]);
    if (pid < 0) ThrowLaunchError(options, LaunchStage::kFork, fork_error);
    WaitForExit(pid);
    ThrowLaunchError(options, failure.stage, failure.error);
  }
  return {pid, output[0]};
}

int ExitStatusOf(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return -1;
}

int WaitForExit(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return ExitStatusOf(status);
}

ProcessResult RunProcess(const LaunchOptions& options) {
  LaunchedProcess child = Launch(options);
  ProcessResult result;
  if (child.output_fd >= 0) {
    std::array<char, 4096> buffer{};
    while (true) {
      const ssize_t n = ::read(child.output_fd, buffer.data(), buffer.size());
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      result.output.append(buffer.data(), static_cast<size_t>(n));
    }
    CloseIfOpen(&child.output_fd);
  }
  result.exit_code = WaitForExit(child.pid);
  return result;
}

ProcessResult RunCommandCapture(const std::string& shell_command, StderrTo stderr_to) {
  std::string line = shell_command;
  if (stderr_to == StderrTo::kOutput) line += " 2>&1";
  if (stderr_to == StderrTo::kDiscard) line += " 2>/dev/null";
  LaunchOptions options;
  options.argv = {"/bin/sh", "-c", line};
  options.output_to = OutputTo::kCapture;
  try {
    return RunProcess(options);
  } catch (const LaunchError&) {
    return {};
  }
}

}  // namespace wsnerf
