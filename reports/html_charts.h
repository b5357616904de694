#pragma once
// The data of the HTML report's charts, which reports/html/report.js draws with Chart.js:
// {"bars": [...], "curves": [...], "controller": [...]}, inlined into the page as JSON.
//   bars: per metric column of Table I and II, each method's mean, std and per-seed values;
//   curves: per scene, the probe PSNR and the training loss of every run (colour = method,
//     line style = seed);
//   controller: per (scene, method, controller panel of reports/telemetry_panels.h), the ctrl_*
//     series of the method's seeds.

#include <string>
#include <vector>

#include "core/json_config.h"
#include "reports/result_store.h"
#include "reports/tables.h"

namespace wsnerf::html {

// Telemetry comes from telemetry.jsonl beside each record's results.json; a missing file, or
// malformed lines (a run still writing its last line: skipped), are named in `notes`. A series
// longer than max_curve_points is thinned to about that many points, the last one kept.
Json ChartData(const Table& table1, const Table& table2, const std::vector<RunRecord>& records,
               int max_curve_points, std::vector<std::string>* notes);

}  // namespace wsnerf::html
