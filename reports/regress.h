#pragma once
// Regression tracking (SPEC section 8): a committed baseline of a result store, and the check
// that compares a new result store against it per cell, with per-metric tolerances, and
// requirements that one method beats another ("sharp-oracle>nerf:psnr").
//
// Cells: for every (method, dataset, metric) a table cell (per seed the mean over the scenes,
// then the mean over seeds, as reports/tables.h) and for every (method, dataset, scene, metric)
// a scene cell (mean over seeds). Both sides are compared on the seeds they share: the baseline
// stores every seed's value, so a result store with extra seeds still compares like for like.
//
// Baseline file (JSON, written by WriteBaseline):
//   {"format": "wsnerf-regress-baseline", "version": 1, "source": {what produced it},
//    "tolerances": {"psnr": 0.2, "scene.psnr": 0.3, ...},   // used unless --tol overrides
//    "requirements": ["sharp-oracle>nerf:psnr@motion", ...],
//    "cells": [{"method", "dataset", "scene" ("" = table cell), "metric",
//               "better": "higher"|"lower", "seeds": [0, 1], "values": {"0": v, "1": v},
//               "mean": v, "scenes": n}, ...]}

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "reports/result_store.h"

namespace wsnerf {

// Absolute tolerances by key: a metric name ("ssim_deblurnerf"), a family ("ssim" matches
// ssim_*), each optionally prefixed "scene." to apply to scene cells only. The most specific key
// wins: scene.<name>, scene.<family>, <name>, <family>; a metric without any is compared exactly.
using Tolerances = std::map<std::string, double>;
// "psnr=0.2,ssim=0.01" -> Tolerances; UserError naming the bad key or value ("--tol" in
// `option`). A key must be a registered metric or family (psnr, ssim, lpips, niqe, arniqa).
Tolerances ParseTolerances(const std::string& text, const std::string& option = "--tol");
double ToleranceFor(const Tolerances& tolerances, const std::string& metric, bool scene_cell);

// "A>B:metric[@dataset][+margin]": A is better than B by more than margin (default 0) in the
// metric's direction, on dataset (default: every dataset where both have the metric).
struct Requirement {
  std::string text;  // as written
  std::string better, worse, metric, dataset;
  double margin = 0;
};
Requirement ParseRequirement(const std::string& text);

struct BaselineCell {
  std::string method, dataset, scene;  // scene "" = the table cell (mean over scenes)
  std::string metric;
  bool higher_is_better = true;
  std::map<uint64_t, double> values;   // seed -> value
  int scenes = 0;                      // scenes averaged per seed (table cells)
  double Mean() const;
  std::string Key() const;             // "method | dataset | scene | metric"
};

// Every cell of a result store. Metrics reported "absent" and metrics whose direction is unknown
// (not in the registry) make no cells.
std::vector<BaselineCell> BuildCells(const std::vector<RunRecord>& records);

struct Baseline {
  // What produced it: {"results": the folder as given, "command": the command line that made
  // those runs (--produced-by), "runs_git_commits": the commits the runs' results.json record,
  // "written_by": {"version", "git_commit"} of the writing wsnerf}; a string in older files.
  Json source;
  Tolerances tolerances;
  std::vector<std::string> requirements;
  std::vector<BaselineCell> cells;
};
Json BaselineToJson(const Baseline& baseline);
// FileError naming the file and field for anything malformed (format, version, types).
Baseline ReadBaseline(const std::string& path);
// Writes atomically.
void WriteBaseline(const std::string& path, const Baseline& baseline);

struct RegressOptions {
  Tolerances tolerances;                   // override the baseline's, key by key
  std::vector<std::string> requirements;   // added to the baseline's
  bool allow_missing = false;              // a baseline cell missing from the results passes
  void Check() const;                      // every tolerance finite and >= 0; requirements parse
};

enum class Verdict {
  kOk,       // "ok": within tolerance
  kBetter,   // "better": beyond tolerance in the metric's good direction
  kWorse,    // "WORSE": beyond tolerance in its bad direction (a failure)
  kMissing,  // "missing": in the baseline, not in the results, or a baseline seed lacking
  kNew,      // "new": in the results only
};
WSNERF_ENUM_NAMES(Verdict, {
    {Verdict::kOk, "ok"}, {Verdict::kBetter, "better"}, {Verdict::kWorse, "WORSE"},
    {Verdict::kMissing, "missing"}, {Verdict::kNew, "new"}})
const char* VerdictName(Verdict verdict);  // as printed and written: "ok", "better", "WORSE", ...

struct CellComparison {
  std::string key, method, dataset, scene, metric;
  std::vector<uint64_t> seeds;         // compared seeds
  std::optional<double> baseline, now;
  double tolerance = 0;
  Verdict verdict = Verdict::kOk;
  bool failed = false;
};

struct RequirementCheck {
  std::string text, dataset;
  std::optional<double> better_value, worse_value;
  bool passed = false;
  std::string message;
};

struct RegressReport {
  std::vector<CellComparison> cells;
  std::vector<RequirementCheck> requirements;
  int failures = 0;
  bool Passed() const { return failures == 0; }
  // Rows of every cell that moved (delta != 0), is missing, new or failed, then the
  // requirements and a summary line.
  std::string Text() const;
  Json ToJson() const;
};

RegressReport Regress(const Baseline& baseline, const std::vector<RunRecord>& records,
                      const RegressOptions& options);

}  // namespace wsnerf
