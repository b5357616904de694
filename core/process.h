#pragma once
// Running a shell command line and capturing what it prints (version probes, git queries, the
// COLMAP steps), so that exit statuses and stderr mean the same for every caller.

#include <string>

namespace wsnerf {

// Where the command's standard error goes. The redirection is appended to the command line, so
// in a line of several commands (`a; b`, `a | b`) it applies to the last one only.
enum class StderrTo {
  kInherit,  // this process's standard error (the terminal, a log)
  kOutput,   // into ProcessResult::output, interleaved with standard output (`2>&1`)
  kDiscard,  // `2>/dev/null`
};

struct ProcessResult {
  // The shell's exit status when it exited: the (last) command's status, 127 when the program
  // was not found. 128 + N when signal N killed it, as `$?` says in a shell (a shell that
  // outlives its killed command reports that value itself, so callers need not tell the two
  // apart). -1 when no shell could be started or its status could not be collected.
  int exit_code = -1;
  // Everything written to standard output (and standard error with kOutput), byte for byte:
  // trailing newlines are kept, NUL bytes too.
  std::string output;
};

// Runs `shell_command` with /bin/sh -c, its standard input this process's, and waits for it.
// A command that cannot be started is reported in exit_code, not thrown.
ProcessResult RunCommandCapture(const std::string& shell_command,
                                StderrTo stderr_to = StderrTo::kInherit);

}  // namespace wsnerf
