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
// lacks method/dataset/scene/seed/mean is a FileError naming it and the field. A run folder
// that also holds failed.json (below) is reported by CollectFailures instead: its latest
// attempt failed, so a results.json there is of an earlier config.
std::vector<RunRecord> CollectResults(const std::string& root);
RunRecord ParseRunRecord(const Json& results, const std::string& path);

// A job the runner could not finish (reports/runner.h): <run_dir>/failed.json, written
// atomically when a job fails (its pose stage, e.g. COLMAP views that did not register, or its
// training process) and removed when the job is attempted again. The tables show such a job
// as failed with its error, rather than as a missing run.
inline constexpr const char* kFailedRunFile = "failed.json";
struct FailedRun {
  std::string path;  // of failed.json
  std::string method, dataset, scene;
  uint64_t seed = 0;
  std::string stage;  // "colmap" | "train"
  std::string error;  // one line
  Json ToJson() const;
};
// Writes <run_dir>/failed.json (creating the folder).
void WriteFailedRun(const std::string& run_dir, const FailedRun& failure);
// Removes <run_dir>/failed.json when present.
void ClearFailedRun(const std::string& run_dir);
// Every failed.json below root (sorted; superseded/ skipped); FileError for a malformed one.
std::vector<FailedRun> CollectFailures(const std::string& root);

}  // namespace wsnerf
