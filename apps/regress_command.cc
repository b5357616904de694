// `wsnerf regress`: compare a result store with a committed baseline (reports/regress.h), or
// write one. Exit codes: 0 within tolerance, 1 a cell got worse beyond its tolerance, is missing
// or a requirement failed, 2 bad input (missing file, bad --tol or --require).

#include <cstdio>
#include <filesystem>
#include <set>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "reports/regress.h"

namespace wsnerf {
namespace {
// Not an internal error: the check ran and found a regression (same code CI scripts test for).
constexpr int kExitRegressed = 1;
}  // namespace

int RunRegressCommand(int argc, char** argv) {
  CLI::App app("Compare the results of RUNS with a baseline per metric and cell (exit 1 when "
               "something got worse beyond tolerance), or write a baseline",
               argv[0]);
  std::string baseline_path, write_path, results, tol, out;
  std::vector<std::string> requirements;
  RegressOptions options;
  CLI::Option* check = app.add_option("--baseline", baseline_path, "Baseline JSON to compare with");
  CLI::Option* write =
      app.add_option("--write-baseline", write_path,
                     "Write a baseline of RUNS here instead (records --tol and --require)");
  check->excludes(write);
  app.add_option("--results", results, "Folder of runs (searched for results.json)")->required();
  app.add_option("--tol", tol,
                 "Absolute tolerances, e.g. psnr=0.2,ssim=0.01,lpips=0.01,niqe=0.05; keys are "
                 "metric names or families, 'scene.' prefix for per-scene cells; override the "
                 "baseline's (a metric with none is compared exactly)");
  app.add_option("--require", requirements,
                 "A>B:metric[@dataset][+margin]: method A must beat B (in the metric's direction); "
                 "repeatable, added to the baseline's")
      ->delimiter(',');
  app.add_flag("--allow-missing", options.allow_missing,
               "A baseline cell missing from the results is reported, not a failure");
  app.add_option("--out", out, "Also write the comparison as JSON here");
  std::string produced_by;
  app.add_option("--produced-by", produced_by,
                 "With --write-baseline: the command line that produced the runs (recorded)");
  return ParseAndRun(app, argc, argv, [&]() -> int {
    WSNERF_USER_CHECK(!baseline_path.empty() || !write_path.empty(),
                      "regress: pass --baseline FILE (compare) or --write-baseline FILE");
    options.tolerances = ParseTolerances(tol);
    options.requirements = requirements;
    options.Check();
    const std::vector<RunRecord> records = CollectResults(results);
    WSNERF_USER_CHECK(!records.empty(), "--results '", results, "': no results.json below it");
    if (!write_path.empty()) {
      Baseline baseline;
      std::set<std::string> commits;
      for (const RunRecord& r : records)
        commits.insert(r.results.value("environment", Json::object()).value("git_commit", "unknown"));
      baseline.source = {{"results", results},
                         {"command", produced_by},
                         {"runs_git_commits", commits},
                         {"written_by", {{"version", ProjectVersion()}, {"git_commit", GitCommit()}}}};
      baseline.tolerances = options.tolerances;
      baseline.requirements = requirements;
      baseline.cells = BuildCells(records);
      // The requirements must hold in the results the baseline is made of.
      const RegressReport self = Regress(baseline, records, {});
      WSNERF_USER_CHECK(self.Passed(), "regress: the results do not meet the requirements:\n",
                        self.Text());
      WriteBaseline(write_path, baseline);
      std::printf("wrote %s: %zu cells from %zu runs, %zu requirement(s)\n", write_path.c_str(),
                  baseline.cells.size(), records.size(), requirements.size());
      return kExitOk;
    }
    const Baseline baseline = ReadBaseline(baseline_path);
    const RegressReport report = Regress(baseline, records, options);
    std::printf("regress %s against %s (%zu runs)\n%s", results.c_str(), baseline_path.c_str(),
                records.size(), report.Text().c_str());
    if (!out.empty()) WriteJsonFile(out, report.ToJson());
    return report.Passed() ? kExitOk : kExitRegressed;
  });
}

}  // namespace wsnerf
