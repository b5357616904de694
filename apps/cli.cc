#include "apps/cli.h"

#include <ATen/Parallel.h>

#include <iostream>

namespace wsnerf {

int ParseAndRun(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << app.get_name() << ": " << e.what() << "\n"
              << "Run '" << app.get_name() << " --help' for the options.\n";
    return kExitUserError;
  }
  return body();
}

void AddThreadsOption(CLI::App& app, int* threads) {
  app.add_option("--threads", *threads, "Intra-op threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
}

void ApplyThreads(int threads) {
  if (threads > 0) at::set_num_threads(threads);
}

}  // namespace wsnerf
