#include "core/process.h"

#include <sys/wait.h>

#include <array>
#include <cstdio>

namespace wsnerf {

ProcessResult RunCommandCapture(const std::string& shell_command, StderrTo stderr_to) {
  std::string line = shell_command;
  if (stderr_to == StderrTo::kOutput) line += " 2>&1";
  if (stderr_to == StderrTo::kDiscard) line += " 2>/dev/null";
  ProcessResult result;
  FILE* pipe = ::popen(line.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer{};
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.output.append(buffer.data(), n);
  }
  const int status = ::pclose(pipe);
  if (status == -1) return result;
  if (WIFEXITED(status)) {
    result.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.exit_code = 128 + WTERMSIG(status);
  }
  return result;
}

}  // namespace wsnerf
