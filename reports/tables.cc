#include "reports/tables.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/atomic_file.h"
#include "core/external_method.h"
#include "metrics/metric_registry.h"
#include "reports/significance.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// The blurrf protocol's metrics (metrics/protocol.h).
const std::vector<std::string> kFullReference = {"psnr", "ssim_deblurnerf", "lpips_alex"};

// The dagger of a cell its paired test cannot tell from the column's reference.
constexpr const char* kDagger = "†";

std::string FormatCell(const Cell& cell, const std::string& metric) {
  if (cell.absent) return "absent";
  if (cell.Empty()) return cell.failed > 0 ? "failed" : "-";
  const int d = Decimals(metric);
  const std::string mark = (cell.NotSignificant() ? kDagger : "") + NotRealMark(cell);
  const std::string failed = cell.failed > 0 ? fmt::format(" ({} failed)", cell.failed) : "";
  if (cell.seeds < 2) return fmt::format("{:.{}f}{}{}", cell.mean, d, mark, failed);
  return fmt::format("{:.{}f} ± {:.{}f} (n={}){}{}", cell.mean, d, cell.std, d, cell.seeds, mark,
                     failed);
}

std::vector<std::string> FlatMetrics(const TableSpec& spec) {
  std::vector<std::string> flat;
  for (const ColumnGroup& g : spec.groups)
    for (const std::string& m : g.metrics) flat.push_back(g.name + ":" + m);
  return flat;
}

// Each column's reference row: spec.reference_row where it has a value, else the best row.
std::vector<int> ReferenceRows(const Table& table) {
  std::vector<int> reference = BestRows(table);
  if (table.spec.reference_row.empty()) return reference;
  auto it = std::find(table.rows.begin(), table.rows.end(), table.spec.reference_row);
  for (size_t c = 0; c < reference.size(); ++c) {
    reference[c] = -1;
    if (it == table.rows.end()) continue;
    const Cell& cell = table.cells[it - table.rows.begin()][c];
    if (!cell.Empty() && !cell.absent) reference[c] = static_cast<int>(it - table.rows.begin());
  }
  return reference;
}

// Paired test of every cell against its column's reference over the shared (scene, seed) pairs.
void MarkSignificance(Table* table) {
  const std::vector<int> reference = ReferenceRows(*table);
  for (size_t c = 0; c < reference.size(); ++c) {
    if (reference[c] < 0) continue;
    const Cell& ref = table->cells[reference[c]][c];
    table->cells[reference[c]][c].reference = true;
    for (size_t r = 0; r < table->rows.size(); ++r) {
      Cell& cell = table->cells[r][c];
      if (static_cast<int>(r) == reference[c] || cell.Empty() || cell.absent) continue;
      std::vector<double> differences;
      for (const auto& [key, v] : cell.samples) {
        auto other = ref.samples.find(key);
        if (other != ref.samples.end()) differences.push_back(v - other->second);
      }
      cell.pairs = static_cast<int>(differences.size());
      if (cell.pairs > 0) cell.p_value = PairedSignFlipTest(differences).p_value;
    }
  }
}

}  // namespace

std::string ShortName(const std::string& metric) {
  if (metric.rfind("ssim", 0) == 0) return "SSIM";
  if (metric.rfind("psnr", 0) == 0) return "PSNR";
  if (metric.rfind("lpips", 0) == 0) return "LPIPS";
  std::string upper = metric;
  std::transform(upper.begin(), upper.end(), upper.begin(), ::toupper);
  return upper;
}

int Decimals(const std::string& metric) {
  if (metric.rfind("psnr", 0) == 0) return 2;
  if (metric == "niqe") return 3;
  return 4;
}

std::string GroupTitle(const std::string& group) {
  if (group == "sb") return "SB";
  std::string t = group;
  t[0] = static_cast<char>(::toupper(t[0]));
  return t;
}

// Best row per column (index) among non-empty, non-absent cells.
std::vector<int> BestRows(const Table& table) {
  const std::vector<std::string> flat = FlatMetrics(table.spec);
  std::vector<int> best(flat.size(), -1);
  for (size_t c = 0; c < flat.size(); ++c) {
    const std::string metric = flat[c].substr(flat[c].find(':') + 1);
    for (size_t r = 0; r < table.rows.size(); ++r) {
      const Cell& cell = table.cells[r][c];
      if (cell.Empty() || cell.absent) continue;
      if (best[c] < 0) {
        best[c] = static_cast<int>(r);
        continue;
      }
      const double b = table.cells[best[c]][c].mean;
      if (HigherIsBetter(metric) ? cell.mean > b : cell.mean < b) best[c] = static_cast<int>(r);
    }
  }
  return best;
}

std::string SignificanceNote(const Table& table) {
  bool any = false;
  for (const auto& row : table.cells)
    for (const Cell& cell : row) any |= cell.p_value.has_value();
  if (!any) return "";
  const std::string against = table.spec.reference_row.empty()
                                  ? "its column's best"
                                  : table.spec.reference_row + " (the full model)";
  return fmt::format(
      "{} = not significantly different from {} at 5%: two-sided paired sign-flip permutation "
      "test of the mean difference over the (scene, seed) pairs both ran (exact over all 2^n "
      "sign patterns up to 16 pairs, else 100,000 patterns from a fixed seed); with fewer than "
      "6 pairs no difference can reach 5%.",
      kDagger, against);
}

std::set<std::string> NotRealWeights(const Json& results, const std::string& metric) {
  static const std::map<std::string, std::string> kNames = {
      {"dinov2", "DINOv2"}, {"lpips_alex", "LPIPS (alex)"}, {"lpips_vgg", "LPIPS (vgg)"},
      {"niqe", "NIQE"}, {"arniqa", "ARNIQA"}, {"executors", "executors"}};
  std::set<std::string> out;
  const Json weights = results.value("weights", Json::object());
  if (!weights.is_object()) return out;
  std::set<std::string> metrics;
  for (const Json& m : results.value("metrics", Json::array()))
    if (m.is_string()) metrics.insert(m.get<std::string>());
  for (auto it = weights.begin(); it != weights.end(); ++it) {
    if (it.key() != metric && metrics.count(it.key())) continue;  // another metric's weights
    const Json& v = it.value();
    std::string state;
    if (v == "absent" || v == "random-init") state = v.get<std::string>();
    if (v.is_object() && v.value("random-init", false)) state = "random-init";
    if (state.empty()) continue;
    const auto name = kNames.find(it.key());
    out.insert((name == kNames.end() ? it.key() : name->second) + " " + state);
  }
  return out;
}

std::string NotRealMark(const Cell& cell) { return cell.not_real.empty() ? "" : kNotRealMark; }

std::string NotRealNote(const Table& table) {
  std::string rows;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    std::set<std::string> reasons;
    for (const Cell& cell : table.cells[r]) reasons.insert(cell.not_real.begin(), cell.not_real.end());
    if (reasons.empty()) continue;
    rows += fmt::format("{}{}: {}", rows.empty() ? "" : "; ", table.rows[r], fmt::join(reasons, ", "));
  }
  if (rows.empty()) return "";
  return fmt::format(
      "{} = computed with weights that were not real (random-init: the architecture ran with a "
      "fixed random initialisation, no trained weights were found; absent: no file): {}.",
      kNotRealMark, rows);
}

std::string NiqeScoring(const Json& results) {
  if (!results.contains("evaluation") || !results["evaluation"].is_object()) return "";
  const Json& e = results["evaluation"];
  const int block = e.value("niqe_block_size", 96);
  const std::string model = e.value("niqe_model", std::string("default"));
  std::string text = model == "default" ? std::string("official pristine model")
                                        : fs::path(model).filename().string();
  const Json info = e.value("niqe_model_info", Json::object());
  if (info.contains("fitted_on")) text += " (fitted on " + info["fitted_on"].get<std::string>() + ")";
  text += fmt::format(", {}-px blocks", block);
  if (info.contains("real_split_ordering")) {
    const Json& o = info["real_split_ordering"];
    text += fmt::format(", sharp below blurry on {}/{} of the split's views",
                        o.value("sharp_below_blurry", 0), o.value("views", 0));
  }
  return text;
}

std::string ScoringNote(const Table& table) {
  const std::vector<std::string> flat = FlatMetrics(table.spec);
  std::map<std::string, std::set<std::string>> by_column;
  for (const auto& row : table.cells)
    for (size_t c = 0; c < row.size() && c < flat.size(); ++c)
      by_column[flat[c]].insert(row[c].scored_with.begin(), row[c].scored_with.end());
  std::string note;
  for (const auto& [column, ways] : by_column) {
    if (ways.empty()) continue;
    const std::string group = column.substr(0, column.find(':'));
    const std::string metric = column.substr(column.find(':') + 1);
    note += fmt::format("{}{} ({}): {}.", note.empty() ? "" : " ", ShortName(metric),
                        GroupTitle(group), fmt::join(ways, "; "));
  }
  return note;
}

std::vector<std::string> PaperRowOrder(const Json& rows, const std::string& paper_key) {
  static const std::vector<std::string> kResults = {
      "Deblur-NeRF", "BAD-NeRF", "DP-NeRF", "ExBluRF", "PDRF-10", "Deblurring-3DGS", "BAGS",
      "DeepDeblurRF", "WS-NeRF"};
  static const std::vector<std::string> kAblation = {
      "w/o World State", "w/o Mamba", "w/o Multi-strategy Fusion", "Full Model"};
  std::vector<std::string> order;
  for (const std::string& name : paper_key == "table_ablation" ? kAblation : kResults)
    if (rows.contains(name)) order.push_back(name);
  for (auto it = rows.begin(); it != rows.end(); ++it)
    if (std::find(order.begin(), order.end(), it.key()) == order.end()) order.push_back(it.key());
  return order;
}

TableSpec TableOneSpec() {
  return {"Table I: all results",
          {{"motion", kFullReference}, {"defocus", kFullReference}, {"real", {"niqe", "arniqa"}},
           {"sb", kFullReference}},
          {},
          "table_results",
          ""};
}

TableSpec TableTwoSpec() {
  return {"Table II: ablations",
          {{"motion", kFullReference}, {"defocus", kFullReference}, {"sb", kFullReference}},
          {"ws-nerf/no-world-state", "ws-nerf/no-mamba", "ws-nerf/no-fusion", "ws-nerf"},
          "table_ablation", "ws-nerf"};
}

std::string PaperRowName(const std::string& method, const std::string& paper_key) {
  // An external method (baselines_adapters/, "external:<name>") is the paper's row of its name.
  const std::string name = IsExternalMethod(method) ? ExternalAdapterName(method) : method;
  static const std::map<std::string, std::string> kResults = {
      {"deblur-nerf", "Deblur-NeRF"}, {"bad-nerf", "BAD-NeRF"}, {"dp-nerf", "DP-NeRF"},
      {"exblurf", "ExBluRF"}, {"pdrf", "PDRF-10"}, {"deblurring-3dgs", "Deblurring-3DGS"},
      {"bags", "BAGS"}, {"deepdeblurrf", "DeepDeblurRF"}, {"ws-nerf", "WS-NeRF"}};
  static const std::map<std::string, std::string> kAblation = {
      {"ws-nerf/no-world-state", "w/o World State"}, {"ws-nerf/no-mamba", "w/o Mamba"},
      {"ws-nerf/no-fusion", "w/o Multi-strategy Fusion"}, {"ws-nerf", "Full Model"}};
  const auto& map = paper_key == "table_ablation" ? kAblation : kResults;
  auto it = map.find(name);
  return it == map.end() ? "" : it->second;
}

std::string DatasetGroup(const std::string& dataset) {
  static const std::set<std::string> kGroups = {"motion", "defocus", "real", "sb"};
  if (kGroups.count(dataset)) return dataset;
  const size_t cut = dataset.find_last_of("-/");
  if (cut != std::string::npos && kGroups.count(dataset.substr(cut + 1)))
    return dataset.substr(cut + 1);
  return "";
}

Table BuildTable(const TableSpec& spec, const std::vector<RunRecord>& records,
                 const std::vector<FailedRun>& failures) {
  Table table;
  table.spec = spec;
  table.rows = spec.rows;
  if (table.rows.empty()) {
    // Ablation variants ("ws-nerf/no-mamba") belong to Table II only.
    for (const RunRecord& r : records)
      if (r.method.find('/') == std::string::npos &&
          std::find(table.rows.begin(), table.rows.end(), r.method) == table.rows.end())
        table.rows.push_back(r.method);
    for (const FailedRun& f : failures)
      if (f.method.find('/') == std::string::npos &&
          std::find(table.rows.begin(), table.rows.end(), f.method) == table.rows.end())
        table.rows.push_back(f.method);
  }
  std::set<std::string> groups;
  for (const ColumnGroup& g : spec.groups) groups.insert(g.name);
  for (const FailedRun& f : failures)
    if (groups.count(DatasetGroup(f.dataset)) &&
        std::find(table.rows.begin(), table.rows.end(), f.method) != table.rows.end())
      table.failures.push_back(f);
  const std::vector<std::string> flat = FlatMetrics(spec);
  table.cells.assign(table.rows.size(), std::vector<Cell>(flat.size()));
  for (size_t r = 0; r < table.rows.size(); ++r) {
    for (size_t c = 0; c < flat.size(); ++c) {
      const std::string group = flat[c].substr(0, flat[c].find(':'));
      const std::string metric = flat[c].substr(flat[c].find(':') + 1);
      // seed -> scene -> value
      std::map<uint64_t, std::map<std::string, double>> by_seed;
      bool absent = false;
      std::set<std::string> not_real, scored_with;
      for (const RunRecord& rec : records) {
        if (rec.method != table.rows[r] || DatasetGroup(rec.dataset) != group) continue;
        if (!rec.mean.contains(metric)) continue;
        if (rec.mean[metric] == "absent") {
          absent = true;
          continue;
        }
        by_seed[rec.seed][rec.dataset + "/" + rec.scene] = rec.mean[metric].get<double>();
        not_real.merge(NotRealWeights(rec.results, metric));
        if (metric == "niqe") {
          if (const std::string how = NiqeScoring(rec.results); !how.empty()) scored_with.insert(how);
        }
      }
      Cell& cell = table.cells[r][c];
      cell.not_real = std::move(not_real);
      cell.scored_with = std::move(scored_with);
      for (const auto& [seed, scenes] : by_seed)
        for (const auto& [scene, v] : scenes)
          cell.samples[scene + "#" + std::to_string(seed)] = v;
      for (const FailedRun& f : table.failures)
        if (f.method == table.rows[r] && DatasetGroup(f.dataset) == group &&
            !cell.samples.count(f.dataset + "/" + f.scene + "#" + std::to_string(f.seed)))
          ++cell.failed;
      cell.absent = absent && by_seed.empty();
      std::vector<double> seed_means;
      for (const auto& [seed, scenes] : by_seed) {
        (void)seed;
        double sum = 0;
        for (const auto& [scene, v] : scenes) {
          (void)scene;
          sum += v;
        }
        seed_means.push_back(sum / scenes.size());
        cell.scenes = std::max(cell.scenes, static_cast<int>(scenes.size()));
      }
      cell.seeds = static_cast<int>(seed_means.size());
      if (cell.seeds > 0) {
        double mean = 0;
        for (double v : seed_means) mean += v;
        mean /= cell.seeds;
        double var = 0;
        for (double v : seed_means) var += (v - mean) * (v - mean);
        cell.mean = mean;
        cell.std = cell.seeds > 1 ? std::sqrt(var / (cell.seeds - 1)) : 0.0;  // sample std
      }
    }
  }
  MarkSignificance(&table);
  return table;
}

std::optional<Json> ReadPaperTables(const std::string& path) {
  std::error_code ec;
  if (path.empty() || !fs::exists(path, ec)) return std::nullopt;
  return ReadJsonFile(path);
}

std::string RenderMarkdown(const Table& table, const std::optional<Json>& paper) {
  const std::vector<std::string> flat = FlatMetrics(table.spec);
  const std::vector<int> best = BestRows(table);
  std::string md = "### " + table.spec.title + " (ours: mean ± std over seeds)\n\n| method |";
  std::string rule = "|---|";
  for (const ColumnGroup& g : table.spec.groups) {
    for (const std::string& m : g.metrics) {
      md += " " + GroupTitle(g.name) + " " + ShortName(m) + (HigherIsBetter(m) ? "↑" : "↓") + " |";
      rule += "---|";
    }
  }
  md += "\n" + rule + "\n";
  if (table.rows.empty()) md += "| (no runs found) |" + std::string(flat.size(), '|') + "\n";
  for (size_t r = 0; r < table.rows.size(); ++r) {
    md += "| " + table.rows[r] + " |";
    for (size_t c = 0; c < flat.size(); ++c) {
      const std::string metric = flat[c].substr(flat[c].find(':') + 1);
      std::string text = FormatCell(table.cells[r][c], metric);
      if (best[c] == static_cast<int>(r) && table.rows.size() > 1) text = "**" + text + "**";
      md += " " + text + " |";
    }
    md += "\n";
  }
  std::set<int> seeds, scenes;
  for (const auto& row : table.cells)
    for (const Cell& cell : row)
      if (cell.seeds > 0) {
        seeds.insert(cell.seeds);
        scenes.insert(cell.scenes);
      }
  md += fmt::format("\nSeeds per cell: {}; scenes per cell: {}. '-' = no run, 'absent' = the "
                    "metric's weights were not available.\n",
                    seeds.empty() ? "-" : fmt::format("{}", fmt::join(seeds, ", ")),
                    scenes.empty() ? "-" : fmt::format("{}", fmt::join(scenes, ", ")));
  if (const std::string note = SignificanceNote(table); !note.empty()) md += "\n" + note + "\n";
  if (const std::string note = NotRealNote(table); !note.empty()) md += "\n" + note + "\n";
  if (const std::string note = ScoringNote(table); !note.empty()) md += "\n" + note + "\n";
  if (const std::string failed = RenderFailuresMarkdown(table.failures); !failed.empty())
    md += "\n" + failed;
  if (paper && paper->contains(table.spec.paper_key)) {
    md += "\nThe paper's numbers (BlurRF data, as printed; not comparable to our generated data "
          "except in ordering):\n\n| paper row | ours |";
    for (const ColumnGroup& g : table.spec.groups)
      for (const std::string& m : g.metrics) md += " " + GroupTitle(g.name) + " " + ShortName(m) + " |";
    md += "\n" + rule + "---|\n";
    const Json& rows = (*paper)[table.spec.paper_key];
    for (const std::string& key : PaperRowOrder(rows, table.spec.paper_key)) {
      const auto it = rows.find(key);
      std::string ours;  // a native and an external run of one method share a paper row
      for (const std::string& method : table.rows)
        if (PaperRowName(method, table.spec.paper_key) == it.key())
          ours += (ours.empty() ? "" : ", ") + method;
      md += "| " + it.key() + " | " + ours + " |";
      for (const ColumnGroup& g : table.spec.groups) {
        const Json& values = it.value().contains(g.name) ? it.value()[g.name] : Json();
        for (size_t k = 0; k < g.metrics.size(); ++k) {
          if (values.is_array() && k < values.size())
            md += " " + fmt::format("{:.{}f}", values[k].get<double>(), Decimals(g.metrics[k])) + " |";
          else
            md += " - |";
        }
      }
      md += "\n";
    }
  }
  return md;
}

std::string RenderLatex(const Table& table) {
  const std::vector<std::string> flat = FlatMetrics(table.spec);
  const std::vector<int> best = BestRows(table);
  std::string tex = "% " + table.spec.title + " (generated by wsnerf tables)\n";
  tex += "\\begin{tabular}{l" + std::string(flat.size(), 'c') + "}\n\\toprule\n";
  for (const ColumnGroup& g : table.spec.groups)
    tex += fmt::format(" & \\multicolumn{{{}}}{{c}}{{{}}}", g.metrics.size(), GroupTitle(g.name));
  tex += " \\\\\n";
  size_t col = 2;
  for (const ColumnGroup& g : table.spec.groups) {
    tex += fmt::format("\\cmidrule(lr){{{}-{}}}", col, col + g.metrics.size() - 1);
    col += g.metrics.size();
  }
  tex += "\nMethod";
  for (const ColumnGroup& g : table.spec.groups)
    for (const std::string& m : g.metrics)
      tex += " & " + ShortName(m) + (HigherIsBetter(m) ? "$\\uparrow$" : "$\\downarrow$");
  tex += " \\\\\n\\midrule\n";
  for (size_t r = 0; r < table.rows.size(); ++r) {
    tex += table.rows[r];
    for (size_t c = 0; c < flat.size(); ++c) {
      const std::string metric = flat[c].substr(flat[c].find(':') + 1);
      const Cell& cell = table.cells[r][c];
      std::string text = cell.absent ? "absent"
                         : cell.Empty() ? (cell.failed > 0 ? "failed" : "--")
                                        : fmt::format("{:.{}f}", cell.mean, Decimals(metric));
      if (cell.seeds > 1)
        text += fmt::format("$\\pm${:.{}f}\\,({})", cell.std, Decimals(metric), cell.seeds);
      if (cell.NotSignificant()) text += "$^\\dagger$";
      if (!cell.not_real.empty()) text += "$^\\ddagger$";
      if (best[c] == static_cast<int>(r) && table.rows.size() > 1) text = "\\textbf{" + text + "}";
      tex += " & " + text;
    }
    tex += " \\\\\n";
  }
  tex += "\\bottomrule\n\\end{tabular}\n";
  if (const std::string note = SignificanceNote(table); !note.empty())
    tex += "% " + std::string(note).replace(0, std::string(kDagger).size(), "$^\\dagger$") + "\n";
  if (const std::string note = NotRealNote(table); !note.empty())
    tex += "% " + std::string(note).replace(0, std::string(kNotRealMark).size(), "$^\\ddagger$") +
           "\n";
  if (const std::string note = ScoringNote(table); !note.empty()) tex += "% " + note + "\n";
  return tex;
}

std::string RenderCsv(const Table& table) {
  // The last four columns: the paired test against the column's reference row.
  std::string csv =
      "method,group,metric,mean,std,seeds,scenes,state,reference,pairs,p_value,not_significant,"
      "failed,not_real\n";
  const std::vector<std::string> flat = FlatMetrics(table.spec);
  for (size_t r = 0; r < table.rows.size(); ++r) {
    for (size_t c = 0; c < flat.size(); ++c) {
      const Cell& cell = table.cells[r][c];
      const std::string group = flat[c].substr(0, flat[c].find(':'));
      const std::string metric = flat[c].substr(flat[c].find(':') + 1);
      const std::string state = cell.absent  ? "absent"
                                : cell.Empty() ? (cell.failed > 0 ? "failed" : "missing")
                                               : "ok";
      csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", table.rows[r], group, metric,
                         cell.Empty() || cell.absent ? "" : fmt::format("{:.6g}", cell.mean),
                         cell.Empty() || cell.absent ? "" : fmt::format("{:.6g}", cell.std),
                         cell.seeds, cell.scenes, state, cell.reference ? 1 : 0, cell.pairs,
                         cell.p_value ? fmt::format("{:.6g}", *cell.p_value) : "",
                         cell.NotSignificant() ? 1 : 0, cell.failed,
                         fmt::format("{}", fmt::join(cell.not_real, "; ")));
    }
  }
  return csv;
}

std::string RenderFailuresMarkdown(const std::vector<FailedRun>& failures) {
  if (failures.empty()) return "";
  std::string md = "Failed jobs (not in the means):\n\n";
  for (const FailedRun& f : failures)
    md += fmt::format("- {}/{} {} seed {} ({}): {}\n", f.dataset, f.scene, f.method, f.seed,
                      f.stage, f.error);
  return md;
}

std::string RenderPerSceneMarkdown(const std::vector<RunRecord>& records,
                                   const std::vector<FailedRun>& failures) {
  // (dataset, scene, method) -> metric -> values over seeds
  std::map<std::tuple<std::string, std::string, std::string>, std::map<std::string, std::vector<double>>>
      cells;
  std::set<std::string> metrics;
  std::map<std::tuple<std::string, std::string, std::string>, std::set<std::string>> not_real;
  for (const RunRecord& r : records) {
    not_real[{r.dataset, r.scene, r.method}].merge(NotRealWeights(r.results, ""));
    auto& row = cells[{r.dataset, r.scene, r.method}];
    for (auto it = r.mean.begin(); it != r.mean.end(); ++it) {
      metrics.insert(it.key());
      if (it.value().is_number()) row[it.key()].push_back(it.value().get<double>());
    }
  }
  // Rows whose every seed failed (a row with some runs keeps its values; the list names the rest).
  std::set<std::tuple<std::string, std::string, std::string>> failed_rows;
  for (const FailedRun& f : failures) {
    const auto key = std::make_tuple(f.dataset, f.scene, f.method);
    if (!cells.count(key)) failed_rows.insert(key);
  }
  for (const auto& key : failed_rows) cells[key];
  std::string md = "### Per scene (mean over seeds)\n\n| dataset | scene | method | seeds |";
  std::string rule = "|---|---|---|---|";
  for (const std::string& m : metrics) {
    md += " " + m + " |";
    rule += "---|";
  }
  md += "\n" + rule + "\n";
  for (const auto& [key, row] : cells) {
    size_t seeds = 0;
    for (const auto& [m, v] : row) {
      (void)m;
      seeds = std::max(seeds, v.size());
    }
    const bool marked = not_real.count(key) && !not_real[key].empty();
    md += fmt::format("| {} | {} | {}{} | {} |", std::get<0>(key), std::get<1>(key), std::get<2>(key),
                      marked ? kNotRealMark : "", seeds);
    for (const std::string& m : metrics) {
      auto it = row.find(m);
      if (failed_rows.count(key)) {
        md += " failed |";
        continue;
      }
      if (it == row.end() || it->second.empty()) {
        md += " absent |";
        continue;
      }
      double sum = 0;
      for (double v : it->second) sum += v;
      md += " " + fmt::format("{:.{}f}", sum / it->second.size(), Decimals(m)) + " |";
    }
    md += "\n";
  }
  std::set<std::string> reasons;
  for (const auto& [key, set] : not_real) reasons.insert(set.begin(), set.end());
  if (!reasons.empty())
    md += fmt::format("\n{} = the method ran with weights that were not real: {}.\n", kNotRealMark,
                      fmt::join(reasons, ", "));
  if (const std::string failed = RenderFailuresMarkdown(failures); !failed.empty()) md += "\n" + failed;
  return md;
}

std::string WriteTables(const std::vector<RunRecord>& records, const std::string& out_dir,
                        const std::optional<Json>& paper, const std::vector<FailedRun>& failures) {
  CreateDirectories(out_dir);
  std::string both;
  int index = 1;
  for (const TableSpec& spec : {TableOneSpec(), TableTwoSpec()}) {
    const Table table = BuildTable(spec, records, failures);
    const std::string md = RenderMarkdown(table, paper);
    const std::string stem = (fs::path(out_dir) / ("table" + std::to_string(index++))).string();
    WriteFileAtomic(stem + ".md", md);
    WriteFileAtomic(stem + ".tex", RenderLatex(table));
    WriteFileAtomic(stem + ".csv", RenderCsv(table));
    both += md + "\n";
  }
  WriteFileAtomic((fs::path(out_dir) / "per_scene.md").string(),
                   RenderPerSceneMarkdown(records, failures));
  return both;
}

}  // namespace wsnerf
