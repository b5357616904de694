#include <cstdio>

#include "apps/cli.h"
#include "apps/commands.h"
#include "reports/runner.h"

namespace wsnerf {

int RunBenchCommand(int argc, char** argv) {
  CLI::App app("Run an experiment matrix: skip done jobs, run the rest locally or emit Slurm",
               argv[0]);
  std::string matrix_path;
  RunnerOptions options;
  bool slurm = false;
  SlurmOptions slurm_options;
  app.add_option("matrix", matrix_path, "Matrix JSON file (see configs/matrices/)")
      ->required()->check(CLI::ExistingFile);
  std::string data_root;
  app.add_option("--data-root", data_root,
                 "Folder that relative dataset roots refer to (default: the matrix file's folder)");
  app.add_option("--runs", options.runs_root, "Root of the run directories")->capture_default_str();
  app.add_option("--jobs", options.jobs, "Jobs at once on this machine")->capture_default_str();
  app.add_option("--threads-per-job", options.threads_per_job, "Threads per job (0 = cores/jobs)");
  app.add_option("--models", options.models_dir, "Folder with weight files");
  app.add_flag("--dry-run", options.dry_run, "Print the plan (done / to run) and stop");
  app.add_option("--only-job", options.only_job, "Run only this job index (Slurm array task)");
  app.add_flag("--slurm", slurm, "Write sbatch scripts (array + afterok tables job) instead");
  app.add_option("--slurm-partition", slurm_options.partition, "Slurm partition");
  app.add_option("--slurm-cpus", slurm_options.cpus_per_task, "CPUs per array task");
  app.add_option("--slurm-time", slurm_options.time_limit, "Time limit per task");
  app.add_option("--slurm-throttle", slurm_options.max_parallel, "At most N tasks at once");
  return ParseAndRun(app, argc, argv, [&] {
    const MatrixSpec spec = ReadMatrixFile(matrix_path, data_root);
    if (slurm) {
      const std::string submit = WriteSlurmScripts(spec, matrix_path, options, slurm_options);
      std::printf("wrote %s (run it on the cluster's login node)\n", submit.c_str());
      return kExitOk;
    }
    const std::vector<JobStatus> statuses = RunMatrix(spec, options);
    int failed = 0;
    for (const JobStatus& s : statuses) failed += s.state == JobState::kFailed;
    if (failed > 0) {
      std::fprintf(stderr, "%d job(s) failed:\n", failed);
      for (const JobStatus& s : statuses)
        if (s.state == JobState::kFailed) std::fprintf(stderr, "  %s: %s\n", s.job.run_dir.c_str(), s.message.c_str());
      return kExitInternalError;
    }
    return kExitOk;
  });
}

}  // namespace wsnerf
