#include "core/run_folder.h"

#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/sha256.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// "" when config.json is unreadable or has no hash: such a folder counts as another config.
std::string ExistingHash(const std::string& dir) {
  try {
    return ReadJsonFile(RunConfigPath(dir)).value("config_hash", std::string());
  } catch (const std::exception&) {
    return "";
  }
}

std::string WaysOut(const RunFolderOptions& o) {
  if (o.offers_supersede && o.offers_overwrite) {
    return "choose another --out, pass --supersede to move it into superseded/ or --overwrite "
           "to discard it";
  }
  if (o.offers_supersede)
    return "choose another --out or pass --supersede to move it into superseded/";
  if (o.offers_overwrite) return "choose another --out or pass --overwrite to discard it";
  return "choose another --out";
}

void ReplaceRun(const std::string& dir, const std::string& existing, const RunFolderOptions& o) {
  fs::path keep;  // empty: discard
  if (!o.overwrite) {
    const std::string name = existing.empty() ? std::string("unknown") : existing.substr(0, 12);
    keep = fs::path(dir) / kSupersededFolder / name;
    for (int k = 2; fs::exists(keep); ++k) {
      keep = fs::path(dir) / kSupersededFolder / (name + "-" + std::to_string(k));
    }
    fs::create_directories(keep);
    if (o.log_supersede) {
      LogInfo("{}: holds a run of another config (hash {}); moved to {}", dir, name, keep.string());
    }
  }
  for (const std::string& name : o.entries) {
    const fs::path path = fs::path(dir) / name;
    if (!fs::exists(path)) continue;
    if (keep.empty()) {
      fs::remove_all(path);
    } else {
      fs::rename(path, keep / name);  // same file system: atomic, nothing copied
    }
  }
}

}  // namespace

std::string RunConfigPath(const std::string& dir) {
  return (fs::path(dir) / "config.json").string();
}
std::string RunResultsPath(const std::string& dir) {
  return (fs::path(dir) / "results.json").string();
}

std::string ConfigHash(const Json& config) {
  Json c = config;
  c.erase("config_hash");
  return Sha256Hex(c.dump());
}

std::optional<Json> ReadDoneResults(const std::string& dir, const std::string& hash) {
  const std::string path = RunResultsPath(dir);
  if (!fs::exists(path)) return std::nullopt;
  try {
    Json results = ReadJsonFile(path);
    if (results.value("config_hash", std::string()) == hash) return results;
  } catch (const std::exception&) {}
  return std::nullopt;
}

bool RunIsDone(const std::string& dir, const std::string& hash) {
  return ReadDoneResults(dir, hash).has_value();
}

void RunFolderOptions::Check() const {
  WSNERF_CHECK(!kind.empty() && !entries.empty(), "RunFolderOptions: kind and entries are needed");
  for (const std::string& name : entries) {
    WSNERF_CHECK(!name.empty() && name.find('/') == std::string::npos && name != kSupersededFolder,
                 "RunFolderOptions: entry '", name, "' must be a plain name other than ",
                 kSupersededFolder);
  }
  WSNERF_CHECK((offers_overwrite || !overwrite) && (offers_supersede || !supersede),
               "RunFolderOptions: overwrite/supersede set without being offered");
}

void ClaimRunFolder(const std::string& dir, const Json& config, const RunFolderOptions& options) {
  options.Check();
  const std::string hash = config.at("config_hash").get<std::string>();
  if (fs::exists(RunConfigPath(dir))) {
    const std::string existing = ExistingHash(dir);
    if (existing == hash && !options.rewrite_same_config) return;
    if (existing != hash) {
      WSNERF_USER_CHECK(options.overwrite || options.supersede, dir, ": holds a ", options.kind,
                        " with a different config (hash ", existing.substr(0, 12), " vs ",
                        hash.substr(0, 12), "); ", WaysOut(options));
      ReplaceRun(dir, existing, options);
    }
  }
  CreateDirectories(dir);
  WriteJsonFile(RunConfigPath(dir), config);
}

RunLogFile::RunLogFile(const std::string& dir) { SetLogFile((fs::path(dir) / "log.txt").string()); }
RunLogFile::~RunLogFile() { SetLogFile(""); }

}  // namespace wsnerf
