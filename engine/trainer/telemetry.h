#pragma once
// telemetry.jsonl: one JSON object per line with "step" and every scalar of that step (losses,
// learning rates, rays/s, probe PSNR, the hooks' scalars). Lines are flushed as written; on a
// resume the lines after the checkpoint's step are dropped so the file matches the state.

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

#include "core/json_config.h"

namespace wsnerf {

class TelemetryWriter {
 public:
  TelemetryWriter() = default;
  // Opens `path` for appending; when keep_until_step >= 0, first removes lines whose "step" is
  // greater than it (a resumed run), and an empty file is started when it is < 0 (fresh run).
  TelemetryWriter(const std::string& path, int64_t keep_until_step);
  ~TelemetryWriter();
  TelemetryWriter(const TelemetryWriter&) = delete;
  TelemetryWriter& operator=(const TelemetryWriter&) = delete;
  void Write(const Json& record);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  FILE* file_ = nullptr;
};

// Reads all records of a telemetry file (tests, reports). FileError on a malformed line.
std::vector<Json> ReadTelemetry(const std::string& path);

}  // namespace wsnerf
