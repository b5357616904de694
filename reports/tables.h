#pragma once
// Table I (all results: motion | defocus | real | SB) and Table II (ablations: motion | defocus
// | SB) of the paper, from the result store, as Markdown, LaTeX (booktabs, best in bold) and CSV,
// plus a per-scene table. Each cell is mean +- std over seeds of the scene-averaged metric, with
// the seed count when above one, and a dagger where a paired test over (scene, seed) cannot
// tell it from its column's reference (the best; ws-nerf in Table II) at 5%.

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "reports/result_store.h"

namespace wsnerf {

struct ColumnGroup {
  std::string name;                  // motion | defocus | real | sb
  std::vector<std::string> metrics;  // results.json metric names
};

struct TableSpec {
  std::string title;
  std::vector<ColumnGroup> groups;
  std::vector<std::string> rows;        // method names in display order; empty = all present
  std::string paper_key;                // "table_results" | "table_ablation" in the paper file
  // Row every other row is compared with (paired test, reports/significance.h); "" = the best
  // row of each column. Table II compares with the full model, ws-nerf.
  std::string reference_row;
};
TableSpec TableOneSpec();
TableSpec TableTwoSpec();

// Which column group a dataset belongs to: its name, or its last '-'/'/'-separated token, when
// that is motion|defocus|real|sb; "" otherwise.
std::string DatasetGroup(const std::string& dataset);

struct Cell {
  int seeds = 0;        // number of seeds that contributed
  int scenes = 0;       // scenes averaged per seed
  double mean = 0, std = 0;
  bool absent = false;  // some contributing run reported the metric as absent
  // Per (scene, seed) values, "dataset/scene#seed" -> value: the units the paired test pairs.
  std::map<std::string, double> samples;
  // Paired sign-flip test against the column's reference row over the (scene, seed) pairs both
  // have; unset for the reference itself and where no pair exists.
  std::optional<double> p_value;
  int pairs = 0;
  bool reference = false;  // this cell is its column's reference
  // (scene, seed) units of this row and group whose job failed (reports/result_store.h
  // FailedRun): not in the mean; a cell with no value and failures shows "failed".
  int failed = 0;
  // What was not real in the runs behind the value ("DINOv2 random-init", "LPIPS (alex)
  // absent"): weights that a method or this metric ran with at random init or without. A cell
  // with any is marked (NotRealMark) and the table's note names them.
  std::set<std::string> not_real;
  // How a no-reference metric (NIQE) was scored: model and block size of the runs behind it
  // (results.json "evaluation"), named by the table's note (ScoringNote).
  std::set<std::string> scored_with;
  bool NotSignificant(double alpha = 0.05) const { return p_value && *p_value >= alpha; }
  bool Empty() const { return seeds == 0 && !absent; }
};

struct Table {
  TableSpec spec;
  std::vector<std::string> rows;
  std::vector<std::vector<Cell>> cells;  // [row][flattened group metric]
  std::vector<FailedRun> failures;       // the failed jobs of this table's rows and groups
};

// Rendering conventions that the Markdown/LaTeX/CSV tables and the HTML report share (a
// metric's direction: metrics/metric_registry.h HigherIsBetter).
std::string ShortName(const std::string& metric);  // "PSNR", "SSIM", "LPIPS", "NIQE", ...
int Decimals(const std::string& metric);
std::string GroupTitle(const std::string& group);  // "motion" -> "Motion", "sb" -> "SB"
// Best row per column (index; -1 where no cell has a value) among non-empty, non-absent cells.
std::vector<int> BestRows(const Table& table);
// The sentence that explains the dagger; "" when no cell was tested.
std::string SignificanceNote(const Table& table);
// The sign on a cell computed with random-init or absent weights ("" when none), and the note
// that explains it, row by row ("" when no cell has it).
inline constexpr const char* kNotRealMark = "‡";
std::string NotRealMark(const Cell& cell);
std::string NotRealNote(const Table& table);
// "NIQE (Real): <model>, <block>-px blocks[, sharp below blurry on k/n of the split's views]";
// "" when no NIQE cell has a value.
std::string ScoringNote(const Table& table);
// A run's NIQE scoring as ScoringNote names it, from its results.json ("" for runs that predate
// the "evaluation" record).
std::string NiqeScoring(const Json& results);
// What a run's results.json says was not real for `metric`'s value: every component of its
// "weights" record that is "random-init" or "absent", except the weights of other metrics.
std::set<std::string> NotRealWeights(const Json& results, const std::string& metric);
// The row of configs/paper_tables.json's table `paper_key` ("table_results" | "table_ablation")
// that a method of ours (native, or "external:<name>") reproduces; "" for none.
std::string PaperRowName(const std::string& method, const std::string& paper_key);
// The keys of a paper table in the paper's row order (unknown keys after, in file order).
std::vector<std::string> PaperRowOrder(const Json& rows, const std::string& paper_key);

// failures (CollectFailures) count into the cells of their method and group, and a method
// whose every job failed still gets its row (in Table I; Table II's rows are fixed).
Table BuildTable(const TableSpec& spec, const std::vector<RunRecord>& records,
                 const std::vector<FailedRun>& failures = {});

// The paper's numbers (reference/paper_tables.json layout); nullopt when the file is absent.
std::optional<Json> ReadPaperTables(const std::string& path);

std::string RenderMarkdown(const Table& table, const std::optional<Json>& paper);
std::string RenderLatex(const Table& table);
std::string RenderCsv(const Table& table);
// Failed jobs get a row of "failed" cells and are listed with their errors below the table.
std::string RenderPerSceneMarkdown(const std::vector<RunRecord>& records,
                                   const std::vector<FailedRun>& failures = {});
// "Failed jobs (not in the means):" and one line per job with its stage and error; "" for none.
std::string RenderFailuresMarkdown(const std::vector<FailedRun>& failures);

// Writes table1.{md,tex,csv}, table2.{md,tex,csv}, per_scene.md into out_dir (atomically) and
// returns the Markdown of both tables.
std::string WriteTables(const std::vector<RunRecord>& records, const std::string& out_dir,
                        const std::optional<Json>& paper,
                        const std::vector<FailedRun>& failures = {});

}  // namespace wsnerf
