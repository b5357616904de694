#include "core/telemetry_file.h"

#include <fstream>
#include <limits>

#include "core/error.h"

namespace wsnerf {
namespace {

bool IsBlank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

bool HasNumericStep(const Json& record) {
  const auto step = record.find("step");
  return step != record.end() && step->is_number();
}

// Why `record` (a parsed line) is not a telemetry record; nullptr when it is one.
const char* BadLineReason(const Json& record, bool require_step) {
  if (record.is_discarded()) return "is not valid JSON";
  if (!record.is_object()) return "is not a JSON object";
  if (require_step && !HasNumericStep(record)) return "has no numeric \"step\"";
  return nullptr;
}

}  // namespace

TelemetryFile ReadTelemetryFile(const std::string& path, const TelemetryReadOptions& options) {
  std::ifstream in(path);
  WSNERF_FILE_CHECK(in.good(), path, "cannot open telemetry");
  TelemetryFile file;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (IsBlank(line)) continue;
    Json record = Json::parse(line, nullptr, /*allow_exceptions=*/false);
    const char* reason = BadLineReason(record, options.require_step);
    if (reason == nullptr) {
      file.records.push_back(std::move(record));
      continue;
    }
    WSNERF_FILE_CHECK(options.bad_lines == BadTelemetryLines::kSkip, path, "line ", number, " ",
                      reason);
    ++file.bad_lines;
  }
  return file;
}

std::map<std::string, TelemetrySeries> TelemetrySeriesOf(const std::vector<Json>& records) {
  std::map<std::string, TelemetrySeries> series;
  for (const Json& record : records) {
    if (!HasNumericStep(record)) continue;
    const double step = record["step"].get<double>();
    for (auto it = record.begin(); it != record.end(); ++it) {
      if (it.key() == "step") continue;
      double value;
      if (it->is_number()) {
        value = it->get<double>();
      } else if (it->is_boolean()) {
        value = it->get<bool>() ? 1.0 : 0.0;
      } else if (it->is_null()) {
        value = std::numeric_limits<double>::quiet_NaN();
      } else {
        continue;
      }
      TelemetrySeries& s = series[it.key()];
      s.steps.push_back(step);
      s.values.push_back(value);
    }
  }
  return series;
}

}  // namespace wsnerf
