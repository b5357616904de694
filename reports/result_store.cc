#include "reports/result_store.h"

#include <algorithm>
#include <filesystem>

#include "core/atomic_file.h"
#include "methods/run_method.h"

namespace wsnerf {
namespace fs = std::filesystem;

RunRecord ParseRunRecord(const Json& results, const std::string& path) {
  WSNERF_FILE_CHECK(results.is_object(), path, "results.json is not a JSON object");
  RunRecord record;
  record.path = path;
  for (const char* key : {"method", "dataset", "scene", "protocol"}) {
    WSNERF_FILE_CHECK(results.contains(key) && results[key].is_string(), path, "field '", key,
                      "' is missing or not a string");
  }
  WSNERF_FILE_CHECK(results.contains("seed") && results["seed"].is_number_unsigned(), path,
                    "field 'seed' is missing or not a non-negative integer");
  WSNERF_FILE_CHECK(results.contains("mean") && results["mean"].is_object(), path,
                    "field 'mean' is missing or not an object");
  for (auto it = results["mean"].begin(); it != results["mean"].end(); ++it) {
    WSNERF_FILE_CHECK(it.value().is_number() || it.value() == "absent", path, "field 'mean.",
                      it.key(), "' must be a number or \"absent\"");
  }
  record.method = results["method"];
  record.dataset = results["dataset"];
  record.scene = results["scene"];
  record.protocol = results["protocol"];
  record.seed = results["seed"];
  record.mean = results["mean"];
  if (results.contains("external")) {
    const Json& e = results["external"];
    WSNERF_FILE_CHECK(e.is_object() && e.contains("repository") && e["repository"].is_object() &&
                          e.contains("commands") && e["commands"].is_array(),
                      path, "field 'external' must record the repository and the commands");
    record.external = e;
  }
  record.results = results;
  return record;
}

namespace {

// Files named `name` below root, sorted; superseded/ folders are not entered.
std::vector<std::string> FindRunFiles(const std::string& root, const char* name) {
  std::error_code ec;
  WSNERF_FILE_CHECK(fs::is_directory(root, ec), root, "not a folder of runs");
  std::vector<std::string> paths;
  for (auto it = fs::recursive_directory_iterator(root, ec); it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (ec) break;
    // Runs of earlier configs (methods/run_method.h) are kept, not reported.
    if (it->is_directory() && it->path().filename() == kSupersededFolder) {
      it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file() && it->path().filename() == name) paths.push_back(it->path().string());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

}  // namespace

std::vector<RunRecord> CollectResults(const std::string& root) {
  std::vector<RunRecord> records;
  for (const std::string& path : FindRunFiles(root, "results.json")) {
    std::error_code ec;
    if (fs::exists(fs::path(path).parent_path() / kFailedRunFile, ec)) continue;  // see the header
    records.push_back(ParseRunRecord(ReadJsonFile(path), path));
  }
  return records;
}

Json FailedRun::ToJson() const {
  return {{"method", method}, {"dataset", dataset}, {"scene", scene}, {"seed", seed},
          {"stage", stage},   {"error", error}};
}

void WriteFailedRun(const std::string& run_dir, const FailedRun& failure) {
  CreateDirectories(run_dir);
  WriteJsonFile((fs::path(run_dir) / kFailedRunFile).string(), failure.ToJson());
}

void ClearFailedRun(const std::string& run_dir) {
  std::error_code ec;
  fs::remove(fs::path(run_dir) / kFailedRunFile, ec);
}

std::vector<FailedRun> CollectFailures(const std::string& root) {
  std::vector<FailedRun> failures;
  for (const std::string& path : FindRunFiles(root, kFailedRunFile)) {
    const Json j = ReadJsonFile(path);
    WSNERF_FILE_CHECK(j.is_object(), path, "failed.json is not a JSON object");
    for (const char* key : {"method", "dataset", "scene", "stage", "error"}) {
      WSNERF_FILE_CHECK(j.contains(key) && j[key].is_string(), path, "field '", key,
                        "' is missing or not a string");
    }
    WSNERF_FILE_CHECK(j.contains("seed") && j["seed"].is_number_unsigned(), path,
                      "field 'seed' is missing or not a non-negative integer");
    FailedRun f;
    f.path = path;
    f.method = j["method"];
    f.dataset = j["dataset"];
    f.scene = j["scene"];
    f.seed = j["seed"];
    f.stage = j["stage"];
    f.error = j["error"];
    failures.push_back(f);
  }
  return failures;
}

}  // namespace wsnerf
