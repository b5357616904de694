#pragma once
// What the program runs on: versions of the libraries, BLAS in use, threads, device, git commit.

#include <string>

#include "core/json_config.h"

namespace wsnerf {

std::string ProjectVersion();
std::string GitCommit();           // from the build, "unknown" outside a git checkout
std::string LibtorchVersion();
std::string BlasLibrary();         // resolved libblas.so.3 path, e.g. ".../openblas-pthread/..."
int NumThreads();
// libtorch defaults to the number of *physical* cores it detects, which is 1 on some 2-vCPU
// machines; use every core the process may run on unless OMP_NUM_THREADS says otherwise.
void UseAllCores();
// Environment block of results.json.
Json EnvironmentJson(const std::string& device);

}  // namespace wsnerf
