#pragma once
// The one way this program starts another (version probes, git queries, the COLMAP steps, an
// adapter's official command, the matrix runner's jobs), so that exit statuses and stderr mean
// the same for every caller, and so that no child outlives us: every child gets SIGKILL when the
// thread that started it dies (PR_SET_PDEATHSIG), also when we are killed with SIGKILL. A job
// left training unseen would run a second time in the same folder when the killed command is
// run again. The signal reaches the started program only, not what it starts in turn: a shell
// running a single command execs it (dash and bash do), so `sh -c 'python train.py'` is covered.

#include <sys/types.h>

#include <string>
#include <utility>
#include <vector>

#include "core/error.h"

namespace wsnerf {

enum class StdinFrom {
  kInherit,  // this process's standard input
  kNull,     // /dev/null
  kClosed,   // no descriptor 0 at all
};

enum class OutputTo {
  kInherit,      // standard output and error are this process's
  kCapture,      // standard output into LaunchedProcess::output_fd; standard error inherited
  kAppendToLog,  // standard output and error appended to LaunchOptions::log_path
};

struct LaunchOptions {
  std::vector<std::string> argv;  // argv[0] is the program's path: $PATH is not searched
  std::string cwd;                // "" = this process's working directory
  // Set (or replaced) in the program's environment, which is otherwise this process's.
  std::vector<std::pair<std::string, std::string>> environment;
  StdinFrom stdin_from = StdinFrom::kInherit;
  OutputTo output_to = OutputTo::kInherit;
  std::string
      log_path;  // kAppendToLog: created (mode 0644) when missing, opened before cwd applies
};

// What failed when a program could not be started: some callers report each differently.
enum class LaunchStage { kPipe, kFork, kDeathSignal, kOpenLog, kChdir, kExec };

// "cannot start <argv[0]>: <strerror>".
class LaunchError : public UserError {
 public:
  LaunchError(const std::string& message, LaunchStage stage) : UserError(message), stage_(stage) {}
  LaunchStage stage() const { return stage_; }

 private:
  LaunchStage stage_;
};

struct LaunchedProcess {
  pid_t pid = -1;
  int output_fd = -1;  // kCapture: the read end of its standard output, the caller's to close
};

// Starts the program and returns once it runs (its exec succeeded); throws LaunchError when it
// could not be started. The caller must collect its exit status (WaitForExit, or waitpid), and
// the thread that starts it must outlive it, or the death signal kills it early (prctl(2)). Safe
// to call from a multithreaded process: the child runs only async-signal-safe code until exec.
LaunchedProcess Launch(const LaunchOptions& options);

// The shell's convention for a wait status: the exit status when it exited, 128 + N when signal
// N killed it, -1 otherwise.
int ExitStatusOf(int wait_status);

// Waits for `pid` (retrying on EINTR) and returns ExitStatusOf its status; -1 when it cannot be
// collected.
int WaitForExit(pid_t pid);

struct ProcessResult {
  // The program's exit status as ExitStatusOf says. Run through a shell: the (last) command's
  // status, 127 when the program was not found, 128 + N when signal N killed it (a shell that
  // outlives its killed command reports that value itself, so callers need not tell the two
  // apart). -1 when it could not be started or its status could not be collected.
  int exit_code = -1;
  // With OutputTo::kCapture, everything written to standard output, byte for byte: trailing
  // newlines are kept, NUL bytes too.
  std::string output;
};

// Launch, read the captured output to its end, wait. Throws LaunchError like Launch.
ProcessResult RunProcess(const LaunchOptions& options);

// Where a shell command's standard error goes. The redirection is appended to the command line,
// so in a line of several commands (`a; b`, `a | b`) it applies to the last one only.
enum class StderrTo {
  kInherit,  // this process's standard error (the terminal, a log)
  kOutput,   // into ProcessResult::output, interleaved with standard output (`2>&1`)
  kDiscard,  // `2>/dev/null`
};

// Runs `shell_command` with /bin/sh -c, its standard input this process's, and waits for it,
// capturing its standard output. A command that cannot be started is reported in exit_code (-1),
// not thrown.
ProcessResult RunCommandCapture(const std::string& shell_command,
                                StderrTo stderr_to = StderrTo::kInherit);

}  // namespace wsnerf
