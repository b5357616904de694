#pragma once
// Runs the jobs of a matrix (SPEC section 8): skips done jobs (results.json with the same config
// hash), runs the rest as `wsnerf train` child processes on a local pool, or writes a Slurm
// array script. While they run, one status line follows them (reports/matrix_progress.h).
// Killing the runner loses nothing: a job is done only once its results.json is written (last,
// atomically), and an interrupted job resumes from its checkpoint.
//
// A method named external:<name> is an adapter job (baselines_adapters/adapter.h): its child
// process is `wsnerf adapter all` (export -> the official command -> import and evaluation),
// with --repo/--python/--set from the matrix's "external" entry and the method's overrides; what
// the matrix leaves empty comes from $WSNERF_REPO_<NAME>, $WSNERF_PYTHON_<NAME> and
// $WSNERF_PYTHON, which the child inherits.
//
// Estimated poses. Before any job runs, every scene of a dataset with "poses": "colmap" that a
// job to run needs gets COLMAP's poses (datasets/colmap_scene.h): once per scene content, into
// <runs_root>/<matrix>/colmap/<dataset>/<scene>-<key12>/, reused while the images are the same;
// its jobs then train on that folder (their config's scene_dir, so a change of content retrains
// them) and their results.json record the poses ("poses": source, registered views, ATE, cache
// key). A scene whose views do not all register fails its jobs with the error ("colmap: 3 of 34
// views did not register: ..."), recorded as <run_dir>/failed.json for the tables; the other
// jobs run. --dry-run only looks the cache up. A Slurm array task (--only-job) prepares only its
// own job's scene, under a lock shared with the other tasks of that scene, so the first one runs
// COLMAP and the rest reuse its folder.
//
// A job whose process fails also leaves failed.json (stage "train", the last line of its log);
// a job found done, or started again, loses it.

#include <string>
#include <vector>

#include "core/enum_names.h"
#include "reports/matrix.h"

namespace wsnerf {

struct RunnerOptions {
  std::string runs_root = "runs";    // run directories go under <runs_root>/<matrix>/...
  int jobs = 1;                      // jobs at once on this machine
  int threads_per_job = 0;           // 0 = cores / jobs
  bool dry_run = false;              // print the plan, run nothing
  std::string models_dir;            // passed to every job
  std::string executable;            // the wsnerf binary (default: this process)
  int only_job = -1;                 // run only this job index (Slurm array task)
  // While jobs train, a status line (job i/N, step, percent, rays/s, job and matrix ETA) is
  // redrawn on a terminal; when stdout is not one, it is printed at most this often.
  double progress_interval_s = 30;
  void Check() const;
};

enum class JobState {
  kPlanned,  // --dry-run: would run
  kDone,     // found done (same config hash): skipped
  kRan,      // ran now and finished
  kFailed,   // its process or its scene's preparation failed (failed.json)
};
WSNERF_ENUM_NAMES(JobState, {
    {JobState::kPlanned, "planned"}, {JobState::kDone, "done"}, {JobState::kRan, "ran"},
    {JobState::kFailed, "failed"}})
const char* JobStateName(JobState state);  // "planned", "done", "ran", "failed"

struct JobStatus {
  Job job;
  JobState state = JobState::kPlanned;
  std::string message;
  double seconds = 0;
};

// Runs (or plans) the matrix; returns one status per job in ResolveJobs order.
std::vector<JobStatus> RunMatrix(const MatrixSpec& spec, const RunnerOptions& options);

struct SlurmOptions {
  std::string partition;        // empty = cluster default
  int cpus_per_task = 2;
  std::string time_limit = "04:00:00";
  int max_parallel = 16;        // array throttle (%N)
  std::string mem = "8G";
  void Check() const;
};

// Writes <runs_root>/<matrix>/slurm/{matrix.json, array.sbatch, tables.sbatch, submit.sh}: one
// array task per job (%A_%a logs, throttle), and an afterok aggregation job that renders the
// tables. The tasks read matrix.json, the spec frozen by FreezeMatrix (absolute dataset roots,
// explicit scenes), with absolute runs, models and executable paths, so that task i runs job i
// of ResolveJobs(spec) whatever the tasks' working directory. matrix_path only names the source
// in a comment ("" = built in). Returns the path of submit.sh.
std::string WriteSlurmScripts(const MatrixSpec& spec, const std::string& matrix_path,
                              const RunnerOptions& options, const SlurmOptions& slurm);

}  // namespace wsnerf
