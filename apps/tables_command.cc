#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/commands.h"
#include "reports/tables.h"

namespace wsnerf {

int RunTablesCommand(int argc, char** argv) {
  CLI::App app("Render Table I and Table II (Markdown, LaTeX, CSV) from a folder of runs",
               argv[0]);
  std::string runs, out, paper;
  app.add_option("runs", runs, "Folder holding run directories (searched for results.json)")
      ->required();
  app.add_option("--out", out, "Output folder (default: <runs>/tables)");
  app.add_option("--paper", paper,
                 "The paper's tables JSON shown side by side (default: configs/paper_tables.json "
                 "of the source tree when present)");
  return ParseAndRun(app, argc, argv, [&] {
    if (out.empty()) out = (std::filesystem::path(runs) / "tables").string();
#ifdef WSNERF_SOURCE_DIR
    if (paper.empty()) paper = std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json";
#endif
    const std::vector<RunRecord> records = CollectResults(runs);
    const std::vector<FailedRun> failures = CollectFailures(runs);  // shown as "failed"
    const std::string md = WriteTables(records, out, ReadPaperTables(paper), failures);
    std::printf("%zu runs%s from %s\n\n%s\nwritten to %s/\n", records.size(),
                failures.empty() ? "" : (" and " + std::to_string(failures.size()) + " failed jobs").c_str(),
                runs.c_str(), md.c_str(), out.c_str());
    return kExitOk;
  });
}

}  // namespace wsnerf
