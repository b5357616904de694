#pragma once
// The README's main job (`wsnerf quick`): generate the quick preset's data, train the 2D
// executors when a method needs them, run the quick matrix, render Table I/II and the HTML
// report. Every stage is resumable: data whose generator.json matches is kept, executors whose
// results.json has the same config are kept, done jobs are skipped (reports/runner.h).

#include <cstdint>
#include <string>
#include <vector>

#include "reports/matrix.h"

namespace wsnerf {

struct QuickJobOptions {
  std::string out_dir = "runs/quick";  // data/, executors/, runs/, tables/ go below it
  std::string matrix_path;             // "" = the embedded quick matrix (QuickMatrix)
  std::string preset = "quick";        // data and training preset: "quick" or "tiny" (CI)
  uint64_t data_seed = 0;              // seed of the generated data
  int jobs = 1;                        // training jobs at once
  std::string models_dir;              // metric weights (LPIPS, ARNIQA, ...)
  std::string paper_tables;            // configs/paper_tables.json ("" = no paper rows)
  void Check() const;
};

struct QuickJobResult {
  int jobs_total = 0;
  int jobs_failed = 0;
  std::string tables_dir;
  std::string tables_markdown;  // Table I and II as printed
  std::string report_path;
  double seconds = 0;
};

// Runs every stage, printing a "== stage: what" header per stage on stdout. A stage whose
// library is not built is named ("NOT AVAILABLE: ...") and what depends on it is left out.
QuickJobResult RunQuickJob(const QuickJobOptions& options);

// The embedded default matrix for `preset` (its name and preset are the preset's), with dataset
// roots relative to out_dir. For the quick preset it carries QuickBudgetOverrides() for every
// job and QuickWsNerfOverrides() for the ws-nerf methods (tiny is already small).
MatrixSpec QuickMatrix(const std::string& preset, const std::string& out_dir);
// What the main job changes of the quick training preset to fit its time and memory bar
// (fewer pixels per step, fewer samples per ray); the quick matrix files carry the same.
const std::vector<std::string>& QuickBudgetOverrides();
// What the main job changes of ws-nerf and its ablations (method_overrides): the reward scores
// the centred half of each reward view's sides; the quick matrix files carry the same.
const std::vector<std::string>& QuickWsNerfOverrides();

// Methods that train towards the 2D executors' estimates (deepdeblurrf, ws-nerf and ablations).
bool NeedsExecutors(const std::string& method);
bool MatrixNeedsExecutors(const MatrixSpec& spec);
// UserError naming the first native method of the matrix that this build cannot run.
void CheckMatrixMethodsRun(const MatrixSpec& spec);
// Points the methods that need them at a finished train-deblur folder (method override
// method_options.executors=DIR).
void UseExecutors(const std::string& executors_dir, MatrixSpec* spec);

// True when data_dir/generator.json records this preset, seed and number of test scenes per
// split (test_scenes 0: the preset's); the data is then kept.
bool GeneratedDataMatches(const std::string& data_dir, const std::string& preset,
                          uint64_t data_seed, int test_scenes = 0);

}  // namespace wsnerf
