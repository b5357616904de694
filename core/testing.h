#pragma once
// Helpers for tests only: where the shared reference data is, and scratch folders.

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

}  // namespace wsnerf::testing
