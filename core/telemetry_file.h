#pragma once
// Reading telemetry.jsonl (engine/trainer/telemetry.h writes it): one JSON object per line with a
// numeric "step" and that step's scalars. One reader for the plots, the HTML report and the
// tests, so that what counts as a bad line is decided in one place; whether a bad line is an
// error is the caller's choice (a report over runs that are still training must not fail on the
// line being written).

#include <map>
#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

enum class BadTelemetryLines {
  kThrow,  // FileError naming the path and the line number
  kSkip,   // left out and counted in TelemetryFile::bad_lines
};

struct TelemetryReadOptions {
  BadTelemetryLines bad_lines = BadTelemetryLines::kThrow;
  // A record without a numeric "step" is a bad line.
  bool require_step = true;
};

struct TelemetryFile {
  std::vector<Json> records;  // the objects of the good lines, in file order
  int bad_lines = 0;          // lines left out (BadTelemetryLines::kSkip only)
};

// Lines holding only spaces, tabs or '\r' are skipped. A bad line is not valid JSON, not a JSON
// object, or (require_step) has no numeric "step". FileError when the file cannot be opened.
TelemetryFile ReadTelemetryFile(const std::string& path, const TelemetryReadOptions& options = {});

// One key against step. A null value (how JSON stores a NaN) is a NaN here.
struct TelemetrySeries {
  std::vector<double> steps;
  std::vector<double> values;
};

// Every plottable key of `records`: numbers, booleans (1 or 0) and nulls (NaN) against the
// record's "step"; strings (an event line's "event") and other types are left out, and so are
// records without a numeric "step".
std::map<std::string, TelemetrySeries> TelemetrySeriesOf(const std::vector<Json>& records);

}  // namespace wsnerf
