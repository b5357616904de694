#pragma once
// The HTML report's tables: Table I and II (ours, with the paper's numbers in a table of their
// own beside it) and the per-run table. Cells follow reports/tables.h: mean ± std over seeds,
// the seed count, the significance dagger, best in bold.

#include <optional>
#include <string>
#include <vector>

#include "core/json_config.h"
#include "reports/result_store.h"
#include "reports/tables.h"

namespace wsnerf::html {

// A table's metric columns, flattened over its column groups (the order of Table::cells).
struct FlatColumn {
  std::string group, metric;
};
std::vector<FlatColumn> FlatColumns(const TableSpec& spec);

// "↑" where higher is better, else "↓" (metrics/metric_registry.h).
std::string Arrow(const std::string& metric);

// The <section> of `table` (id "table-1": its own table is "table-1", the paper's
// "table-1-paper"): ours, the paper's beside it where `paper` has the table, and the note on
// seeds and significance.
std::string TableSectionHtml(const Table& table, const std::optional<Json>& paper,
                             const std::string& id);

// Every (dataset, scene, method, seed) with its metrics and timings: the per-scene table keeps
// every seed.
std::string PerRunTableHtml(const std::vector<RunRecord>& records);

}  // namespace wsnerf::html
