#pragma once
// Progress of a running matrix (`wsnerf bench`, `wsnerf quick`). The jobs are `wsnerf train`
// child processes whose output goes to their runner_log.txt, so the runner follows them through
// the telemetry.jsonl each trainer appends to (a line every log_every steps with "step",
// "rays_per_s" and "train_seconds"). MatrixProgress turns what it reads into one status line:
//
//   [2/5] bad-nerf motion/scene000 seed 0: step 1200/3000 (40%) 24.1k rays/s ETA 3m05s | matrix 1/5 finished, ETA 14m20s
//
// Estimates: a job's seconds per step come from the wall-clock times at which the runner saw
// its steps advance (train_seconds / step before that); a job's set-up (before its first
// telemetry line) and its render + evaluation (after its last step) are the means measured on
// the finished jobs. A job not yet started is estimated from its method's seconds per step
// (measured on jobs of that method, else the mean over all methods) times its iterations. The
// matrix ETA schedules the remaining work on the runner's parallel slots in order; it reads "?"
// until some job has advanced. StatusLine prints such lines: redrawn in place on a terminal,
// plain lines at most every `plain_interval_s` otherwise.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace wsnerf {

// The last regular (not "event") telemetry records of a file, read from its tail.
struct TelemetrySnapshot {
  int64_t step = 0;
  double train_seconds = 0;  // trainer's own clock (excludes probes and checkpoints)
  double rays_per_s = 0;     // mean over the last few records after step 0
};
// Empty when the file is missing, holds no complete regular record, or was last written before
// `not_before` (a stale file of an earlier run that the new child has not rewritten yet).
std::optional<TelemetrySnapshot> ReadTelemetryTail(
    const std::string& path,
    std::optional<std::filesystem::file_time_type> not_before = std::nullopt);

class MatrixProgress {
 public:
  struct JobInfo {
    std::string method, dataset, scene;
    uint64_t seed = 0;
    int64_t total_steps = 0;  // the resolved config's trainer.iterations
    std::string run_dir;      // telemetry.jsonl is read from here by Poll
  };
  // `jobs`: the jobs this run will run, in order (numbered 1..N in the line); `slots`: how many
  // run at once.
  MatrixProgress(std::vector<JobInfo> jobs, int slots);

  // Times are seconds on any monotonic clock (the runner: since it started).
  void Start(size_t k, double now_s);
  void Finish(size_t k, double now_s, bool ok);
  // Reads every running job's telemetry.jsonl (ignoring files older than the job's start).
  void Poll(double now_s);
  // What Poll does with one reading (tests feed synthetic readings through it).
  void Observe(size_t k, double now_s, const TelemetrySnapshot& snapshot);

  // Seconds left: for one running job, and for the whole matrix; NaN when unknown.
  double JobRemaining(size_t k, double now_s) const;
  double MatrixRemaining(double now_s) const;
  std::string Line(double now_s) const;
  size_t finished() const { return finished_; }

 private:
  enum class State { kPending, kRunning, kDone, kFailed };
  struct Track {
    JobInfo info;
    State state = State::kPending;
    double start_s = 0, end_s = 0;
    std::filesystem::file_time_type file_start{};
    bool seen = false;           // a telemetry record was observed
    double first_s = 0, last_change_s = 0;
    int64_t first_step = 0, step = 0;
    double train_seconds = 0, rays_per_s = 0;
    double reached_end_s = -1;   // when step == total_steps was first seen
  };
  double SecondsPerStep(const Track& t) const;  // NaN when unknown
  double MethodSecondsPerStep(const std::string& method) const;
  double MeanSetup() const;
  double MeanFinishing() const;
  double Estimate(const Track& t) const;  // a pending job's whole duration
  double Remaining(const Track& t, double now_s) const;
  std::string JobPart(size_t k, double now_s) const;

  std::vector<Track> tracks_;
  int slots_;
  size_t finished_ = 0;
};

// One status line, redrawn in place ("\r", erase to the end of line) on a terminal, where it is
// cut to the terminal's width; elsewhere printed as a plain line at most every plain_interval_s
// (counting from the last line of any kind, so short jobs print none).
class StatusLine {
 public:
  explicit StatusLine(FILE* out = stdout, double plain_interval_s = 30);
  // Shows `line` (a terminal: at most every 0.5 s unless force).
  void Show(const std::string& line, bool force = false);
  // Before printing other output: erases a drawn line (terminal) and restarts the plain interval.
  void Clear();
  bool tty() const { return tty_; }

 private:
  FILE* out_;
  bool tty_;
  double interval_s_;
  bool drawn_ = false;
  double last_s_;
  double Now() const;
};

}  // namespace wsnerf
