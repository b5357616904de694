#include "reports/result_store.h"

#include <algorithm>
#include <filesystem>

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

std::vector<RunRecord> CollectResults(const std::string& root) {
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
    if (it->is_regular_file() && it->path().filename() == "results.json")
      paths.push_back(it->path().string());
  }
  std::sort(paths.begin(), paths.end());
  std::vector<RunRecord> records;
  for (const std::string& path : paths) records.push_back(ParseRunRecord(ReadJsonFile(path), path));
  return records;
}

}  // namespace wsnerf
