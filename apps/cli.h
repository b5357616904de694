#pragma once
// CLI11 glue shared by the subcommands: exit codes and error messages of SPEC section 9.

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace wsnerf {

constexpr int kExitOk = 0;
constexpr int kExitInternalError = 1;
constexpr int kExitUserError = 2;

// Parses argv into `app`; --help prints and returns 0, a parse error prints the reason and a
// hint and returns 2; otherwise runs `body` and returns its result. Exceptions from `body`
// propagate to main(), which maps UserError to 2 and anything else to 1.
int ParseAndRun(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

// Adds --threads N (0 = libtorch default) and applies it before `body` runs.
void AddThreadsOption(CLI::App& app, int* threads);
void ApplyThreads(int threads);

}  // namespace wsnerf
