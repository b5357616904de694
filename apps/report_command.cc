#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/commands.h"
#include "reports/html_report.h"
#include "reports/tables.h"

namespace wsnerf {

int RunReportCommand(int argc, char** argv) {
  CLI::App app("Write one self-contained HTML report (report.html: tables, plots, test views; "
               "images and scripts inlined, opens offline) from a folder of runs",
               argv[0]);
  std::string runs, out, paper;
  HtmlReportOptions options;
  app.add_option("runs", runs, "Folder holding run directories (searched for results.json)")
      ->required()->check(CLI::ExistingDirectory);
  app.add_option("--out", out, "Output folder for report.html (default: <runs>/tables)");
  app.add_option("--paper", paper,
                 "The paper's tables JSON shown beside ours (default: configs/paper_tables.json "
                 "of the source tree when present)");
  app.add_option("--title", options.title, "Title of the page")->capture_default_str();
  app.add_option("--views", options.max_views_per_scene, "Test views per scene in the image grid")
      ->capture_default_str();
  return ParseAndRun(app, argc, argv, [&] {
    if (out.empty()) out = (std::filesystem::path(runs) / "tables").string();
#ifdef WSNERF_SOURCE_DIR
    if (paper.empty()) paper = std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json";
#endif
    const HtmlReportResult result = WriteHtmlReport(runs, out, ReadPaperTables(paper), options);
    for (const std::string& w : result.warnings) std::fprintf(stderr, "report: %s\n", w.c_str());
    std::printf("%zu runs from %s: wrote %s (%.1f MB)\n", result.runs, runs.c_str(),
                result.path.c_str(), result.bytes / 1e6);
    return kExitOk;
  });
}

}  // namespace wsnerf
