#include "engine/trainer/telemetry.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/telemetry_file.h"

namespace wsnerf {

TelemetryWriter::TelemetryWriter(const std::string& path, int64_t keep_until_step) : path_(path) {
  std::string kept;
  if (keep_until_step >= 0 && std::filesystem::exists(path)) {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      Json record = Json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (record.is_discarded()) break;  // a torn last line of a killed run
      if (record.value("step", int64_t{0}) > keep_until_step) continue;
      kept += line + "\n";
    }
  }
  WriteFileAtomic(path, kept);
  file_ = std::fopen(path.c_str(), "ab");
  WSNERF_FILE_CHECK(file_ != nullptr, path, "cannot open for appending");
}

TelemetryWriter::~TelemetryWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void TelemetryWriter::Write(const Json& record) {
  if (file_ == nullptr) return;
  const std::string line = record.dump() + "\n";
  std::fwrite(line.data(), 1, line.size(), file_);
  std::fflush(file_);
}

std::vector<Json> ReadTelemetry(const std::string& path) {
  TelemetryReadOptions options;
  options.require_step = false;  // any JSON object is a record (event lines included)
  return ReadTelemetryFile(path, options).records;
}

}  // namespace wsnerf
