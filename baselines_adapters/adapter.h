#pragma once
// One external-method job (`wsnerf adapter`, the matrix runner's `external:<name>` entries):
//   export  the scene in the method's layout                 -> <out>/export/{data/, manifest.json}
//   run     its command steps in the official repository    -> <out>/external/{log.txt, output/,
//           (stdout and stderr into log.txt; output.partial/   <config_file>, run.json}
//           renamed to output/ and run.json written last, atomically, only when every step exits 0)
//   import  its test renders mapped to our test views        -> <out>/renders/test/<view>.png,
//           evaluated with our metrics                          <out>/results.json (last, atomic)
// The run directory is the one of SPEC section 2; results.json has the fields of a native run
// (method "external:<name>", protocol, mean, per_image, sha256 ...) plus "external": the
// repository's URL, path and git commit, the command lines, their exit codes and the log, so that
// `tables`, `report` and `regress` read it like any other run.
//
// Where the repository and the Python interpreter come from (first that is set):
//   repository  --repo, $WSNERF_REPO_<NAME>, the spec's default_repo
//   python      --python, $WSNERF_PYTHON_<NAME>, $WSNERF_PYTHON, /usr/bin/python3 (Debian's, which sees
//               the python3-* packages), "python3" on PATH where there is none
// <NAME> is the adapter name upper-cased with '-' as '_' (WSNERF_REPO_DEBLUR_NERF).
// Errors a user can fix (no repository, a failing step, missing renders) are UserErrors (exit 2)
// that name the method, the command and the log.

#include <cstdint>
#include <string>
#include <vector>

#include "baselines_adapters/adapter_spec.h"
#include "baselines_adapters/layouts.h"
#include "core/json_config.h"

namespace wsnerf {

struct AdapterJob {
  std::string method;                 // "external:<name>" (or just <name>)
  std::string scene_dir;              // a scene folder ReadScene understands
  std::string out_dir;                // the run directory
  std::string dataset;                // recorded name; default: the scene folder's parent name
  uint64_t seed = 0;
  std::string protocol = "auto";      // auto | blurrf | nerfbaselines | real
  std::string repo;                   // see above
  std::string python;                 // see above
  std::vector<std::string> sets;      // "variable=value" for the spec's template variables
  std::string specs_dir;              // "" = DefaultAdapterSpecDir()
  std::string models_dir;             // metric weights (--models / $WSNERF_MODELS)
  int frustum_points = 20000;         // colmap layout without a scene model (layouts.h)
  bool supersede = false;             // move a run of another config into superseded/<hash>/
  void Check() const;
};

// Environment variable names for an adapter (WSNERF_REPO_<NAME>, WSNERF_PYTHON_<NAME>).
std::string AdapterRepoEnvVar(const std::string& adapter);
std::string AdapterPythonEnvVar(const std::string& adapter);

// config.json content without "config_hash": method, adapter, scene, dataset, seed, protocol, the
// spec file's sha256 and the template variables after --set. Reads only the spec and the folder
// name of the scene (cheap: the runner calls it for every job it plans).
Json ResolveAdapterConfig(const AdapterJob& job);
std::string AdapterConfigHash(const Json& config);  // sha256 of the canonical JSON
bool AdapterJobDone(const std::string& out_dir, const std::string& hash);

ExportManifest AdapterExport(const AdapterJob& job);
// Runs the command steps; returns run.json's content.
Json AdapterRun(const AdapterJob& job);
// Imports and evaluates; returns results.json's content.
Json AdapterImport(const AdapterJob& job);

struct AdapterOutcome {
  bool skipped = false;  // results.json of the same config existed
  std::string results_path;
  Json results;
};
// export (unless done) -> run (unless done) -> import.
AdapterOutcome AdapterAll(const AdapterJob& job);

}  // namespace wsnerf
