#include "reports/runner.h"

#include <sys/wait.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <thread>

#include <fmt/format.h>

#include "core/atomic_file.h"
#include "core/external_method.h"
#include "core/process.h"
#include "core/progress.h"
#include "core/weights.h"
#include "datasets/colmap_scene.h"
#include "methods/run_method.h"
#include "reports/matrix_progress.h"
#include "reports/result_store.h"
#ifdef WSNERF_HAVE_ADAPTERS
#include "baselines_adapters/adapter.h"
#endif

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

RunRequest RequestFor(const MatrixSpec& spec, const Job& job, const RunnerOptions& options) {
  RunRequest request;
  request.method = job.method;
  request.scene_dir = job.scene_dir;
  request.out_dir = job.run_dir;
  request.preset = spec.preset;
  request.overrides = job.overrides;
  request.seed = job.seed;
  request.dataset = job.dataset;
  request.models_dir = options.models_dir;
  request.protocol = spec.protocol;
  return request;
}

std::vector<std::string> TrainArguments(const MatrixSpec& spec, const Job& job,
                                        const RunnerOptions& options, int threads) {
  std::vector<std::string> args = {options.executable, "train",
                                   "--method", job.method,
                                   "--scene", job.scene_dir,
                                   "--out", job.run_dir,
                                   "--preset", spec.preset,
                                   "--seed", std::to_string(job.seed),
                                   "--dataset", job.dataset,
                                   "--protocol", spec.protocol,
                                   // a cell whose matrix or preset changed is trained again;
                                   // the earlier run is kept in superseded/
                                   "--supersede"};
  if (threads > 0) {
    args.push_back("--threads");
    args.push_back(std::to_string(threads));
  }
  if (!options.models_dir.empty()) {
    args.push_back("--models");
    args.push_back(options.models_dir);
  }
  for (const std::string& o : job.overrides) {
    args.push_back("--set");
    args.push_back(o);
  }
  return args;
}

#ifdef WSNERF_HAVE_ADAPTERS
// An external:<name> job: the adapter's options come from the matrix's "external" entry (the
// environment fills what it leaves empty, see baselines_adapters/adapter.h); only the
// method's own overrides reach it (as --set of its template variables): the matrix-wide
// overrides are trainer options of the native methods.
AdapterJob ExternalJobFor(const MatrixSpec& spec, const Job& job, const RunnerOptions& options) {
  AdapterJob a;
  a.method = job.method;
  a.scene_dir = job.scene_dir;
  a.out_dir = job.run_dir;
  a.dataset = job.dataset;
  a.seed = job.seed;
  a.protocol = spec.protocol;
  a.models_dir = options.models_dir;
  a.supersede = true;
  auto it = spec.external.find(job.method);
  if (it != spec.external.end()) {
    a.repo = it->second.repo;
    a.python = it->second.python;
    a.sets = it->second.sets;
  }
  auto o = spec.method_overrides.find(job.method);
  if (o != spec.method_overrides.end()) a.sets.insert(a.sets.end(), o->second.begin(), o->second.end());
  return a;
}

std::vector<std::string> AdapterArguments(const AdapterJob& a, const RunnerOptions& options,
                                          int threads) {
  std::vector<std::string> args = {options.executable, "adapter", "all",
                                   "--method", a.method, "--scene", a.scene_dir,
                                   "--out", a.out_dir, "--seed", std::to_string(a.seed),
                                   "--dataset", a.dataset, "--protocol", a.protocol,
                                   "--supersede"};
  if (!a.repo.empty()) args.insert(args.end(), {"--repo", a.repo});
  if (!a.python.empty()) args.insert(args.end(), {"--python", a.python});
  for (const std::string& s : a.sets) args.insert(args.end(), {"--set", s});
  if (!options.models_dir.empty()) args.insert(args.end(), {"--models", options.models_dir});
  if (threads > 0) args.insert(args.end(), {"--threads", std::to_string(threads)});
  return args;
}
#endif

// The job's config hash and whether its results.json already holds it; total training steps.
bool JobIsDone(const MatrixSpec& spec, const Job& job, const RunnerOptions& options,
               int64_t* total_steps) {
  *total_steps = 0;
  if (IsExternalMethod(job.method)) {
#ifdef WSNERF_HAVE_ADAPTERS
    const Json config = ResolveAdapterConfig(ExternalJobFor(spec, job, options));
    return AdapterJobDone(job.run_dir, AdapterConfigHash(config));
#else
    throw UserError("job " + job.run_dir + ": external methods need the baselines_adapters library");
#endif
  }
  const Json config = ResolveRunConfig(RequestFor(spec, job, options));
  if (config.contains("trainer") && config["trainer"].is_object())
    *total_steps = config["trainer"].value("iterations", int64_t{0});
  return RunIsDone(job.run_dir, ConfigHash(config));
}

std::vector<std::string> JobArguments(const MatrixSpec& spec, const Job& job,
                                      const RunnerOptions& options, int threads) {
#ifdef WSNERF_HAVE_ADAPTERS
  if (IsExternalMethod(job.method)) return AdapterArguments(ExternalJobFor(spec, job, options), options, threads);
#endif
  return TrainArguments(spec, job, options, threads);
}

// Starts `args` with stdout and stderr appended to log_path, stdin closed; returns the child's
// pid. The child gets SIGKILL when the runner dies (core/process.h): a runner killed alone
// (`kill PID`, the OOM killer) leaves no job training on unseen, which its rerun would start a
// second time in the same run directory.
pid_t Spawn(const std::vector<std::string>& args, const std::string& log_path) {
  LaunchOptions options;
  options.argv = args;
  options.stdin_from = StdinFrom::kClosed;
  options.output_to = OutputTo::kAppendToLog;
  options.log_path = log_path;
  return Launch(options).pid;
}

std::string SelfExecutable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "wsnerf" : self.string();
}

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The last non-empty line of a job's log (its error, when it failed), at most 300 characters.
std::string LastLogLine(const std::string& path) {
  std::string text;
  try {
    text = ReadFileToString(path);
  } catch (const std::exception&) {
    return "";
  }
  const size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string::npos) return "";
  const size_t newline = text.find_last_of('\n', end);
  const size_t begin = newline == std::string::npos ? 0 : newline + 1;
  std::string line = text.substr(begin, end - begin + 1);
  if (line.size() > 300) line = line.substr(0, 297) + "...";
  return line;
}

FailedRun FailureOf(const Job& job, const std::string& stage, const std::string& error) {
  FailedRun f;
  f.method = job.method;
  f.dataset = job.dataset;
  f.scene = job.scene;
  f.seed = job.seed;
  f.stage = stage;
  f.error = error;
  return f;
}

// The pose stage (datasets/colmap_scene.h): for every scene of a "poses": "colmap" dataset that
// a job to consider needs, the estimated-pose folder under
// <runs_root>/<matrix>/colmap/<dataset>/, made once per scene content. Jobs whose scene has one
// train on it (job.scene_dir); the others get their error in pose_errors (same index). With
// dry_run nothing is made: a scene without a folder yet keeps its source folder (the plan shows
// "colmap first"). With only_job (a Slurm array task) only that job's scene is made; the other
// jobs' scenes are only looked up, quietly, so that the plan counts what is done.
void PreparePoses(const MatrixSpec& spec, const RunnerOptions& options, std::vector<Job>* jobs,
                  std::vector<std::string>* pose_errors, std::vector<bool>* colmap_first) {
  pose_errors->assign(jobs->size(), "");
  colmap_first->assign(jobs->size(), false);
  std::map<std::pair<std::string, std::string>, ColmapSceneOutcome> outcomes, looked_up;
  for (size_t i = 0; i < jobs->size(); ++i) {
    Job& job = (*jobs)[i];
    if (job.poses != PosesSource::kColmap) continue;
    const bool mine = options.only_job < 0 || options.only_job == static_cast<int>(i);
    const auto key = std::make_pair(job.dataset, job.scene_dir);
    auto it = outcomes.find(key);
    if (it == outcomes.end() && !mine) {
      // Not this task's job: a quiet lookup, remembered apart (this task's own job, if it
      // shares the scene, still prepares and prints it).
      auto seen = looked_up.find(key);
      if (seen == looked_up.end()) {
        ColmapSceneOptions o;
        o.lookup_only = true;
        const std::string cache_root =
            (fs::path(options.runs_root) / spec.name / "colmap" / job.dataset).string();
        seen = looked_up.emplace(key, PrepareColmapScene(job.scene_dir, cache_root, o)).first;
      }
      const ColmapSceneOutcome& outcome = seen->second;
      if (outcome.Ok()) job.scene_dir = outcome.scene_dir;
      else if (outcome.state == ColmapSceneState::kMissing) (*colmap_first)[i] = true;
      else (*pose_errors)[i] = outcome.error;
      continue;
    }
    if (it == outcomes.end()) {
      ColmapSceneOptions o;
      o.lookup_only = true;
      o.colmap.num_threads = options.threads_per_job > 0 ? options.threads_per_job : -1;
      const std::string cache_root =
          (fs::path(options.runs_root) / spec.name / "colmap" / job.dataset).string();
      const std::string what = job.dataset + "/" + job.scene;
      ColmapSceneOutcome outcome = PrepareColmapScene(job.scene_dir, cache_root, o);
      if (outcome.state == ColmapSceneState::kMissing && !options.dry_run) {
        std::printf("colmap %s: poses from the images (once per scene content, into %s)\n",
                    what.c_str(), outcome.cache_dir.c_str());
        std::fflush(stdout);
        o.lookup_only = false;
        outcome = PrepareColmapScene(job.scene_dir, cache_root, o);
      }
      if (outcome.Ok()) {
        const Json& r = outcome.record;
        std::string ate;
        if (r.contains("ate") && r["ate"].is_number())
          ate = fmt::format("; ATE {:.4g} (Sim(3)-aligned to the given poses)", r["ate"].get<double>());
        std::printf("colmap %s: %s, %d of %d views registered%s -> %s\n", what.c_str(),
                    outcome.state == ColmapSceneState::kCached
                        ? "cached"
                        : fmt::format("made in {}", FormatDuration(outcome.seconds)).c_str(),
                    r.value("registered", 0), r.value("images", 0), ate.c_str(),
                    outcome.scene_dir.c_str());
      } else if (outcome.state == ColmapSceneState::kMissing) {
        std::printf("colmap %s: not estimated yet (runs before its jobs)\n", what.c_str());
      } else {
        std::printf("FAILED colmap %s: %s\n", what.c_str(), outcome.error.c_str());
      }
      std::fflush(stdout);
      it = outcomes.emplace(key, outcome).first;
    }
    const ColmapSceneOutcome& outcome = it->second;
    if (outcome.Ok()) {
      job.scene_dir = outcome.scene_dir;
    } else if (outcome.state == ColmapSceneState::kMissing) {
      (*colmap_first)[i] = true;
    } else {
      (*pose_errors)[i] = outcome.error;
    }
  }
}

// What RunMatrix found before running anything.
struct MatrixPlan {
  std::vector<JobStatus> statuses;              // one per job, in ResolveJobs order
  std::deque<size_t> todo;                      // the jobs to run now
  std::vector<MatrixProgress::JobInfo> to_run;  // in todo's order
  size_t pose_failed = 0;
  size_t colmap_planned = 0;
};

// Each job's state before the run; failed.json written or cleared for the jobs this process owns
// (all of them, or --only-job's).
MatrixPlan PlanJobs(const MatrixSpec& spec, const RunnerOptions& options,
                    const std::vector<Job>& jobs, const std::vector<std::string>& pose_errors,
                    const std::vector<bool>& colmap_first) {
  MatrixPlan plan;
  for (size_t i = 0; i < jobs.size(); ++i) {
    JobStatus status{jobs[i], JobState::kPlanned, "", 0};
    const bool mine = options.only_job < 0 || options.only_job == static_cast<int>(i);
    int64_t total = 0;
    if (!pose_errors[i].empty()) {
      status.state = JobState::kFailed;
      status.message = pose_errors[i];
      ++plan.pose_failed;
      if (!options.dry_run && mine)
        WriteFailedRun(jobs[i].run_dir, FailureOf(jobs[i], "colmap", pose_errors[i]));
    } else if (colmap_first[i]) {
      status.message = "colmap first";
      if (mine) ++plan.colmap_planned;
    } else if (JobIsDone(spec, jobs[i], options, &total)) {
      status.state = JobState::kDone;
      if (!options.dry_run && mine) ClearFailedRun(jobs[i].run_dir);
    } else if (mine) {
      if (!options.dry_run) ClearFailedRun(jobs[i].run_dir);
      plan.todo.push_back(i);
      plan.to_run.push_back(
          {jobs[i].method, jobs[i].dataset, jobs[i].scene, jobs[i].seed, total, jobs[i].run_dir});
    }
    plan.statuses.push_back(status);
  }
  return plan;
}

void PrintPlan(const MatrixSpec& spec, const RunnerOptions& options, const std::vector<Job>& jobs,
               const MatrixPlan& plan) {
  const auto done = std::count_if(plan.statuses.begin(), plan.statuses.end(),
                                  [](const JobStatus& s) { return s.state == JobState::kDone; });
  std::printf(
      "matrix %s: %zu jobs, %zu done, %zu to run%s\n", spec.name.c_str(), jobs.size(),
      static_cast<size_t>(done), plan.todo.size() + plan.colmap_planned,
      plan.pose_failed > 0 ? fmt::format(", {} failed (colmap)", plan.pose_failed).c_str() : "");
  if (!options.dry_run) return;
  for (const JobStatus& s : plan.statuses)
    std::printf("  %-8s %s%s%s\n", JobStateName(s.state), s.job.run_dir.c_str(),
                s.message.empty() ? "" : ": ", s.message.c_str());
}

// The local pool: plan->todo's jobs as child processes, at most options.jobs at once, each
// writing to its runner_log.txt; what the user sees while one trains is MatrixProgress's line,
// read from the jobs' telemetry.jsonl. The outcomes go into plan->statuses.
class LocalPool {
 public:
  LocalPool(const MatrixSpec& spec, const RunnerOptions& options, const std::vector<Job>& jobs,
            MatrixPlan* plan)
      : spec_(spec),
        options_(options),
        jobs_(jobs),
        plan_(*plan),
        threads_(ThreadsPerJob(options)),
        start_(Clock::now()),
        progress_(plan->to_run, options.jobs),
        line_(stdout, options.progress_interval_s) {}

  void Run() {
    while (!plan_.todo.empty() || !running_.empty()) {
      while (!plan_.todo.empty() && static_cast<int>(running_.size()) < options_.jobs) StartNext();
      int status = 0;
      const pid_t pid = waitpid(-1, &status, WNOHANG);
      if (pid < 0 && errno == EINTR) continue;
      if (pid < 0) break;
      if (pid == 0) {  // all still running
        const double now = Now();
        if (now - last_poll_ >= 1.0) {
          progress_.Poll(now);
          line_.Show(progress_.Line(now));
          last_poll_ = now;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        continue;
      }
      auto it = running_.find(pid);
      if (it == running_.end()) continue;
      const Running finished = it->second;
      running_.erase(it);
      Finish(finished, status);
    }
    line_.Clear();
    PrintSummary();
  }

 private:
  using Clock = std::chrono::steady_clock;
  struct Running {
    size_t job;  // index into jobs / statuses
    size_t k;    // index into to_run (the progress line's numbering)
    Clock::time_point start;
  };

  static int ThreadsPerJob(const RunnerOptions& options) {
    const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    return options.threads_per_job > 0 ? options.threads_per_job
                                       : std::max(1, cores / options.jobs);
  }
  double Now() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  std::string LogOf(size_t i) const {
    return (fs::path(jobs_[i].run_dir) / "runner_log.txt").string();
  }

  void StartNext() {
    const size_t i = plan_.todo.front();
    plan_.todo.pop_front();
    CreateDirectories(jobs_[i].run_dir);
    line_.Clear();
    std::printf("start  %s\n", jobs_[i].run_dir.c_str());
    std::fflush(stdout);
    const size_t k = next_k_++;
    progress_.Start(k, Now());
    running_[Spawn(JobArguments(spec_, jobs_[i], options_, threads_), LogOf(i))] = {i, k,
                                                                                    Clock::now()};
  }

  void Finish(const Running& finished, int status) {
    const size_t i = finished.job;
    JobStatus& s = plan_.statuses[i];
    s.seconds = std::chrono::duration<double>(Clock::now() - finished.start).count();
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    s.state = ok ? JobState::kRan : JobState::kFailed;
    if (!ok) {
      const std::string log = LogOf(i);
      s.message = WIFEXITED(status) ? fmt::format("exit code {}", WEXITSTATUS(status))
                                    : "killed by a signal";
      s.message += "; see " + log;
      const std::string last = LastLogLine(log);
      WriteFailedRun(
          jobs_[i].run_dir,
          FailureOf(jobs_[i], "train", last.empty() ? s.message : last + " (" + s.message + ")"));
    }
    const double now = Now();
    progress_.Poll(now);
    progress_.Finish(finished.k, now, ok);
    line_.Clear();
    std::printf("%-6s %s (%s)%s%s\n", ok ? "done" : "FAILED", jobs_[i].run_dir.c_str(),
                FormatDuration(s.seconds).c_str(), ok ? "" : ": ", s.message.c_str());
    std::fflush(stdout);
    // The matrix's ETA after every job (a log gets it too), while work remains.
    if (!plan_.todo.empty() || !running_.empty()) line_.Show(progress_.Line(now), /*force=*/true);
  }

  void PrintSummary() {
    if (plan_.to_run.empty()) return;
    const auto failed =
        std::count_if(plan_.statuses.begin(), plan_.statuses.end(),
                      [](const JobStatus& s) { return s.state == JobState::kFailed; });
    std::printf("matrix %s: ran %zu jobs in %s%s\n", spec_.name.c_str(), progress_.finished(),
                FormatDuration(Now()).c_str(),
                failed > 0 ? fmt::format(" ({} failed)", failed).c_str() : "");
    std::fflush(stdout);
  }

  const MatrixSpec& spec_;
  const RunnerOptions& options_;
  const std::vector<Job>& jobs_;
  MatrixPlan& plan_;
  const int threads_;
  const Clock::time_point start_;
  std::map<pid_t, Running> running_;
  MatrixProgress progress_;
  StatusLine line_;
  size_t next_k_ = 0;
  double last_poll_ = -1;
};

}  // namespace

const char* JobStateName(JobState state) {
  return EnumName(state);
}

void RunnerOptions::Check() const {
  WSNERF_USER_CHECK(jobs >= 1, "--jobs must be >= 1");
  WSNERF_USER_CHECK(threads_per_job >= 0, "--threads-per-job must be >= 0");
  WSNERF_USER_CHECK(!runs_root.empty(), "--runs must name a folder");
}

void SlurmOptions::Check() const {
  WSNERF_USER_CHECK(cpus_per_task >= 1, "slurm: cpus per task must be >= 1");
  WSNERF_USER_CHECK(max_parallel >= 1, "slurm: array throttle must be >= 1");
}

std::vector<JobStatus> RunMatrix(const MatrixSpec& spec, const RunnerOptions& options_in) {
  RunnerOptions options = options_in;
  options.Check();
  if (options.executable.empty()) options.executable = SelfExecutable();
  std::vector<Job> jobs = ResolveJobs(spec, options.runs_root);
  WSNERF_USER_CHECK(options.only_job < static_cast<int>(jobs.size()), "--only-job ",
                    options.only_job, " is out of range (the matrix has ", jobs.size(), " jobs)");
  // Estimated poses first: the jobs of a "poses": "colmap" dataset train on them, and a scene
  // whose views do not register fails its jobs (failed.json, shown by the tables), not the run.
  std::vector<std::string> pose_errors;
  std::vector<bool> colmap_first;
  PreparePoses(spec, options, &jobs, &pose_errors, &colmap_first);
  MatrixPlan plan = PlanJobs(spec, options, jobs, pose_errors, colmap_first);
  PrintPlan(spec, options, jobs, plan);
  if (options.dry_run) return plan.statuses;
  LocalPool(spec, options, jobs, &plan).Run();
  return plan.statuses;
}

std::string WriteSlurmScripts(const MatrixSpec& spec, const std::string& matrix_path,
                              const RunnerOptions& options, const SlurmOptions& slurm) {
  slurm.Check();
  options.Check();
  // Array tasks start later, on other nodes, in another working directory, and must resolve
  // exactly the jobs planned here: they read the frozen matrix (absolute roots, explicit scene
  // lists, every override, protocol and preset) rather than the user's file, so that neither a
  // --data-root nor an in-memory change (quick's executors) is lost, and editing the original
  // file after submitting cannot shift the array indices. Every path is absolute.
  const MatrixSpec frozen = FreezeMatrix(spec);
  const std::vector<Job> jobs = ResolveJobs(frozen, options.runs_root);
  const std::string exe =
      fs::absolute(options.executable.empty() ? SelfExecutable() : options.executable).string();
  const fs::path dir = fs::absolute(fs::path(options.runs_root) / spec.name / "slurm");
  CreateDirectories(dir.string());
  const std::string logs = (dir / "logs").string();
  CreateDirectories(logs);
  const std::string matrix = (dir / "matrix.json").string();
  WriteFileAtomic(matrix, MatrixToJson(frozen).dump(2) + "\n");
  const std::string runs = fs::absolute(options.runs_root).string();
  // $WSNERF_MODELS is resolved now: the tasks' environment may differ.
  const std::string models_dir = ResolveModelsDir(options.models_dir);
  const std::string models =
      models_dir.empty() ? "" : " --models " + ShellQuote(fs::absolute(models_dir).string());
  std::string header = "#!/bin/bash\n";
  if (!slurm.partition.empty()) header += "#SBATCH --partition=" + slurm.partition + "\n";
  std::string array = header +
      fmt::format("#SBATCH --job-name=wsnerf-{}\n#SBATCH --array=0-{}%{}\n"
                  "#SBATCH --cpus-per-task={}\n#SBATCH --mem={}\n#SBATCH --time={}\n"
                  "#SBATCH --output={}/%A_%a.out\n",
                  spec.name, jobs.size() - 1, slurm.max_parallel, slurm.cpus_per_task, slurm.mem,
                  slurm.time_limit, logs) +
      "# Matrix " + (matrix_path.empty() ? "(built in)" : fs::absolute(matrix_path).string()) +
      ", frozen into " + matrix + ".\n" +
      "# One task per job; a task whose results.json is already valid exits at once.\n"
      "# Extra arguments to this script are passed on (e.g. --dry-run to check a task by hand:\n"
      "#   SLURM_ARRAY_TASK_ID=0 bash array.sbatch --dry-run).\n" +
      fmt::format("exec {} bench {} --runs {} --only-job \"$SLURM_ARRAY_TASK_ID\" --jobs 1 "
                  "--threads-per-job {}{} \"$@\"\n",
                  ShellQuote(exe), ShellQuote(matrix), ShellQuote(runs), slurm.cpus_per_task,
                  models);
  std::string tables = header +
      fmt::format("#SBATCH --job-name=wsnerf-{}-tables\n#SBATCH --cpus-per-task=1\n"
                  "#SBATCH --time=00:30:00\n#SBATCH --output={}/tables_%j.out\n",
                  spec.name, logs) +
      // The aggregation job: the tables, then the HTML report beside them.
      fmt::format("{0} tables {1} --out {2} || exit $?\nexec {0} report {1} --out {2}\n",
                  ShellQuote(exe), ShellQuote((fs::path(runs) / spec.name).string()),
                  ShellQuote((fs::path(runs) / spec.name / "tables").string()));
  // afterany, not afterok: one failed task (a scene COLMAP cannot register, a node lost) must
  // not hold back the tables of every other job; the tables show it as a failed cell
  // (failed.json) and list its error.
  std::string submit = "#!/bin/bash\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n"
                       "array=$(sbatch --parsable array.sbatch)\n"
                       "sbatch --dependency=afterany:${array} tables.sbatch\n"
                       "echo \"submitted array ${array} and its tables job\"\n";
  WriteFileAtomic((dir / "array.sbatch").string(), array);
  WriteFileAtomic((dir / "tables.sbatch").string(), tables);
  WriteFileAtomic((dir / "submit.sh").string(), submit);
  fs::permissions(dir / "submit.sh", fs::perms::owner_exec, fs::perm_options::add);
  return (dir / "submit.sh").string();
}

}  // namespace wsnerf
