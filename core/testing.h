#pragma once
// Helpers for tests only: where the shared reference data is, and scratch folders.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>
#include <string>

namespace wsnerf::testing {

// ../shared/data by default; WSNERF_SHARED_DATA overrides it.
inline std::string SharedDataDir() {
  if (const char* env = std::getenv("WSNERF_SHARED_DATA")) return env;
#ifdef WSNERF_SHARED_DATA_DEFAULT
  return WSNERF_SHARED_DATA_DEFAULT;
#else
  return "../shared/data";
#endif
}
inline std::string SharedData(const std::string& relative) {
  return SharedDataDir() + "/" + relative;
}

// A fresh, empty folder under the system temp dir, unique per test.
inline std::string MakeTempDir(const std::string& name) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() /
                 ("wsnerf_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

struct CommandResult {
  int exit_code = -1;  // -1 when the command did not exit normally
  std::string output;  // stdout and stderr together
};

// Runs a shell command line and captures its output (for end-to-end tests of `wsnerf`).
inline CommandResult RunCommand(const std::string& command_line) {
  CommandResult result;
  FILE* pipe = popen((command_line + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer{};
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

}  // namespace wsnerf::testing
