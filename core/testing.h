#pragma once
// Helpers for tests only: where the shared reference data is, scratch folders, running the
// `wsnerf` program of an end-to-end test.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/process.h"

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
  int exit_code = -1;  // 128 + N when signal N killed it (core/process.h)
  std::string output;  // stdout and stderr together
};

// Runs a shell command line and captures its output (for end-to-end tests of `wsnerf`).
inline CommandResult RunCommand(const std::string& command_line) {
  ProcessResult r = RunCommandCapture(command_line, StderrTo::kOutput);
  return {r.exit_code, std::move(r.output)};
}

#ifdef WSNERF_EXE
// `wsnerf ARGS` with the binary this test target was built against.
inline CommandResult Wsnerf(const std::string& args) {
  return RunCommand(std::string(WSNERF_EXE) + " " + args);
}
#endif

// A whole file as bytes, "" when it cannot be read: unlike ReadFileToString (which throws), it
// serves failure messages that print a log which may not exist yet.
inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace wsnerf::testing
