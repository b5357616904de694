#pragma once
// The self-contained HTML report of a folder of runs (`wsnerf report`, and the last stage of
// `wsnerf quick` and of the Slurm aggregation job): one file, report.html, that opens offline.
// It holds Table I and II as built by reports/tables.h (mean ± std over seeds, the seed count,
// the significance dagger, best in bold) with the paper's numbers in a separate table beside
// each (never mixed into ours), the per-run metrics of every (scene, method, seed), per-method
// metric bars with the seed spread (whiskers = ± std over seeds, dots = each seed), training
// curves from telemetry.jsonl, the controller's telemetry (ctrl_* keys) where a run has it, and
// per scene a grid of test views: ground truth, the nearest blurry training view, each method's
// render. Images are inlined as base64 data URIs; the plots are drawn by Chart.js (vendored
// from npm into reports/vendor/chartjs/ with its MIT licence and compiled into the binary),
// inlined too, from the report's data inlined as JSON.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/json_config.h"
// Callers of the report also use these: ChartJsSource, ChartJsVersion; HtmlEscape,
// Base64Encode, JsonForScript.
#include "reports/html_assets.h"
#include "reports/html_escape.h"
#include "reports/result_store.h"

namespace wsnerf {

struct HtmlReportOptions {
  // Heading and <title> of the page.
  std::string title = "WS-NeRF benchmark report";
  // Shown under the title: which folder the runs came from.
  std::string runs_label;
  // Test views shown per scene in the image grid (the first ones in view order); 0 = no grid.
  int max_views_per_scene = 3;
  // A telemetry series longer than this is thinned to about this many points (every k-th
  // point, the last one always kept).
  int max_curve_points = 300;
  // Image files above this size are not inlined (the grid names them instead).
  size_t max_image_bytes = 4u << 20;
  void Check() const;
};

// The page for `records` (reports/result_store.h). Run folders (the folder of each record's
// results.json) give telemetry.jsonl and renders; results.json's scene_dir gives ground truth
// and blurry inputs. `paper` is reference/paper_tables.json (nullopt: no paper tables). Missing
// or unreadable telemetry, renders or scenes are named in the page's notes, never fatal.
// `warnings` (may be null) receives the same notes. Failed jobs (CollectFailures) show as
// "failed" cells and are named with their errors in the notes.
std::string BuildHtmlReport(const std::vector<RunRecord>& records, const std::optional<Json>& paper,
                            const HtmlReportOptions& options, std::vector<std::string>* warnings,
                            const std::vector<FailedRun>& failures = {});

struct HtmlReportResult {
  std::string path;   // report.html
  size_t runs = 0;    // results.json files read
  size_t bytes = 0;   // size of the page
  std::vector<std::string> warnings;
};

// CollectResults(runs_dir) and CollectFailures(runs_dir) -> out_dir/report.html, written atomically.
HtmlReportResult WriteHtmlReport(const std::string& runs_dir, const std::string& out_dir,
                                 const std::optional<Json>& paper, HtmlReportOptions options);

}  // namespace wsnerf
