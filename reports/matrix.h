#pragma once
// Experiment matrices (SPEC section 8): datasets x scenes x methods x seeds with per-method
// overrides, resolved into jobs whose run directories follow SPEC section 2:
//   <runs_root>/<matrix>/<dataset>/<scene>/<method>/seed<k>/

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"

namespace wsnerf {

// Where a dataset's camera poses come from (its "poses"): "given" (the scene's own pose files)
// or "colmap" (estimated by COLMAP from the scene's images once per scene content before the jobs
// run, cached under <runs_root>/<matrix>/colmap/<dataset>/; see reports/runner.h and
// datasets/colmap_scene.h).
enum class PosesSource { kGiven, kColmap };
WSNERF_ENUM_NAMES(PosesSource, {{PosesSource::kGiven, "given"}, {PosesSource::kColmap, "colmap"}})
// UserError naming `context` for anything but "given" or "colmap".
PosesSource ParsePosesSource(const std::string& name, const std::string& context);
const char* PosesSourceName(PosesSource source);

struct MatrixDataset {
  std::string name;                 // e.g. "motion"; Table I groups by motion|defocus|real|sb
  std::string root;                 // folder whose sub-folders are scenes (relative to the file)
  std::vector<std::string> scenes;  // scene folder names; empty = every sub-folder of root
  std::vector<std::string> methods; // methods run on this dataset; empty = the matrix's methods
  PosesSource poses = PosesSource::kGiven;
  // --set style, for every job on this dataset (after the matrix-wide ones, before the
  // method's): e.g. the real-like split's NIQE model, "evaluation.niqe_model=...".
  std::vector<std::string> overrides;
};

// Where an external method's official code lives (matrix key "external": {"external:<name>":
// {"repo": DIR, "python": PY, "set": ["variable=value", ...]}}); empty fields fall back to the
// environment ($WSNERF_REPO_<NAME>, $WSNERF_PYTHON_<NAME>, $WSNERF_PYTHON) and then to the spec
// (baselines_adapters/adapter.h). A relative repo resolves like the dataset roots.
struct ExternalMethodOptions {
  std::string repo;               // --repo of `wsnerf adapter`
  std::string python;             // --python
  std::vector<std::string> sets;  // --set (the spec's template variables, e.g. iterations=1000)
  bool operator==(const ExternalMethodOptions& o) const {
    return repo == o.repo && python == o.python && sets == o.sets;
  }
};

struct MatrixSpec {
  std::string name = "matrix";
  std::string preset = "tiny";                       // training preset of every job
  std::vector<MatrixDataset> datasets;
  std::vector<std::string> methods;
  std::vector<uint64_t> seeds = {0};
  std::vector<std::string> overrides;                // --set style, for every job
  std::map<std::string, std::vector<std::string>> method_overrides;  // per method
  // Per method: these seeds instead of `seeds` (an official program that takes an hour per run
  // beside native methods that take a minute).
  std::map<std::string, std::vector<uint64_t>> method_seeds;
  const std::vector<uint64_t>& SeedsOf(const std::string& method) const;
  std::string protocol = "auto";
  // For `wsnerf quick --matrix`: test scenes per split that its data stage generates (0 = the
  // preset's). Scene k is the same scene whatever the count (its seed is the data seed, split
  // and k), so a matrix of 3 scenes extends the main job's one.
  int test_scenes = 0;
  // Methods named "external:<name>" run the official code of <name> through
  // baselines_adapters/ (export -> run -> import); their options, keyed by that method name.
  std::map<std::string, ExternalMethodOptions> external;
  void Check() const;
};

// Parses a matrix JSON; `source` names it in errors and relative roots resolve against
// `base_dir`. Unknown keys, wrong types, unknown methods are UserErrors naming the key.
MatrixSpec ParseMatrix(const Json& json, const std::string& source, const std::string& base_dir);
// Relative dataset roots resolve against data_root, or against the file's folder when empty.
MatrixSpec ReadMatrixFile(const std::string& path, const std::string& data_root = "");
// The spec as a matrix file that ParseMatrix reads back to the same spec.
Json MatrixToJson(const MatrixSpec& spec);

struct Job {
  std::string dataset, scene, method;  // method "external:<name>": an adapter job
  uint64_t seed = 0;
  // The scene folder the job trains on: the dataset's scene, or for "poses": "colmap" the
  // estimated-pose folder that the runner puts here before the jobs run.
  std::string scene_dir;
  PosesSource poses = PosesSource::kGiven;  // the dataset's "poses"
  std::string run_dir;
  std::vector<std::string> overrides;  // matrix-wide then per-method
};

// Every job of the matrix in a stable order (dataset, scene, method, seed). Scene folders must
// exist (UserError naming the folder otherwise). The run directory's method folder is the method
// name with '/' and ':' as '+' (ws-nerf+no-mamba, external+deblur-nerf).
std::vector<Job> ResolveJobs(const MatrixSpec& spec, const std::string& runs_root);

// The spec with absolute dataset roots and every dataset's scene list written out (as
// ResolveJobs finds them now), so that it resolves to the same jobs in the same order from any
// working directory and after scene folders are added: what a Slurm array task must read.
MatrixSpec FreezeMatrix(const MatrixSpec& spec);

}  // namespace wsnerf
