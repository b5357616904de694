#pragma once
// The run folder every job writes (`wsnerf train`, `train-deblur`, the baseline adapters):
// config.json holds the resolved config and its config_hash; results.json, written last and
// atomically, marks the run done. A folder whose results.json has the same hash is done (a
// re-run is a no-op); a folder whose config.json holds another config is never silently mixed
// with this one: its run is discarded (--overwrite), moved into superseded/<hash>/
// (--supersede), or the job stops.

#include <optional>
#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

// Folder of a run directory that keeps runs of earlier configs (never read as results).
inline constexpr const char* kSupersededFolder = "superseded";

std::string RunConfigPath(const std::string& dir);   // <dir>/config.json
std::string RunResultsPath(const std::string& dir);  // <dir>/results.json

// sha256 of the config's canonical JSON (sorted keys), "config_hash" left out.
std::string ConfigHash(const Json& config);

// <dir>/results.json when it parses and its config_hash equals `hash`: a missing, unreadable or
// foreign file, or another config's results, is not done.
std::optional<Json> ReadDoneResults(const std::string& dir, const std::string& hash);
bool RunIsDone(const std::string& dir, const std::string& hash);

// How ClaimRunFolder treats a folder that holds another config. The callers differ in what a
// run consists of, which ways out their command line offers and two details (below).
struct RunFolderOptions {
  // Names the run in the refusal: "<dir>: holds a <kind> with a different config (...)".
  std::string kind = "run";
  // A run's files and folders (names in the run folder): moved or removed together.
  std::vector<std::string> entries;
  // The flags the caller's command line has; the refusal names them.
  bool offers_overwrite = false;
  bool offers_supersede = false;
  // The user's choice; overwrite wins when both are set.
  bool overwrite = false;
  bool supersede = false;
  // A log line naming where the superseded run went (`wsnerf train` has one, the adapters not).
  bool log_supersede = false;
  // Write config.json again when it already holds this config (the adapters leave it alone).
  bool rewrite_same_config = true;
  void Check() const;
};

// Makes `dir` hold `config` (which carries its config_hash): a run of another config is moved,
// removed or refused (UserError) as `options` say; then config.json is written.
void ClaimRunFolder(const std::string& dir, const Json& config, const RunFolderOptions& options);

// Copies the log into <dir>/log.txt for as long as it lives.
class RunLogFile {
 public:
  explicit RunLogFile(const std::string& dir);
  ~RunLogFile();
  RunLogFile(const RunLogFile&) = delete;
  RunLogFile& operator=(const RunLogFile&) = delete;
};

}  // namespace wsnerf
