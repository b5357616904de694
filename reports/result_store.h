#pragma once
// The result store: every results.json under a folder, validated.

#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

struct RunRecord {
  std::string path;  // of results.json
  std::string method, dataset, scene;
  uint64_t seed = 0;
  std::string protocol;
  Json mean;         // {metric: number | "absent"}
  Json results;      // the whole file
  // An external method's run (baselines_adapters/: method "external:<name>"): its "external"
  // block (repository URL/path/commit, command lines, log), else null.
  Json external;
};

// Finds results.json files below `root` (recursively, sorted). A file that is not valid JSON or
// lacks method/dataset/scene/seed/mean is a FileError naming it and the field.
std::vector<RunRecord> CollectResults(const std::string& root);
RunRecord ParseRunRecord(const Json& results, const std::string& path);

}  // namespace wsnerf
