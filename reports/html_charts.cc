#include "reports/html_charts.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "core/natural_sort.h"
#include "core/telemetry_file.h"
#include "reports/html_runs.h"
#include "reports/html_tables.h"
#include "reports/telemetry_panels.h"

namespace wsnerf::html {
namespace fs = std::filesystem;
namespace {

using Series = std::map<std::string, TelemetrySeries>;

// Per-seed values of a cell (the scene average of each seed), from its (scene#seed) samples.
std::vector<std::pair<uint64_t, double>> SeedMeans(const Cell& cell) {
  std::map<uint64_t, std::pair<double, int>> sums;
  for (const auto& [key, value] : cell.samples) {
    const size_t hash = key.rfind('#');
    if (hash == std::string::npos) continue;
    auto& s = sums[std::stoull(key.substr(hash + 1))];
    s.first += value;
    s.second += 1;
  }
  std::vector<std::pair<uint64_t, double>> out;
  for (const auto& [seed, s] : sums) out.push_back({seed, s.first / s.second});
  return out;
}

Json BarCharts(const Table& table, const std::string& table_label) {
  Json charts = Json::array();
  const std::vector<FlatColumn> flat = FlatColumns(table.spec);
  for (size_t c = 0; c < flat.size(); ++c) {
    Json methods = Json::array(), means = Json::array(), stds = Json::array(),
         seeds = Json::array();
    bool any = false;
    for (size_t r = 0; r < table.rows.size(); ++r) {
      const Cell& cell = table.cells[r][c];
      if (cell.Empty() || cell.absent) continue;
      any = true;
      methods.push_back(table.rows[r]);
      means.push_back(cell.mean);
      stds.push_back(cell.std);
      Json points = Json::array();
      for (const auto& [seed, value] : SeedMeans(cell))
        points.push_back({{"seed", seed}, {"value", value}});
      seeds.push_back(points);
    }
    if (!any) continue;
    charts.push_back({{"title", fmt::format("{}: {} {}{}", table_label, GroupTitle(flat[c].group),
                                            ShortName(flat[c].metric), Arrow(flat[c].metric))},
                      {"metric", flat[c].metric},
                      {"methods", methods},
                      {"means", means},
                      {"stds", stds},
                      {"seeds", seeds}});
  }
  return charts;
}

// `color` and `dash` pick the line's colour and dash pattern in the page (method and seed).
Json SeriesJson(const std::string& label, const std::vector<double>& x,
                const std::vector<double>& y, int max_points, int color, int dash) {
  const size_t n = x.size();
  const size_t stride =
      max_points > 0 && n > static_cast<size_t>(max_points) ? (n + max_points - 1) / max_points : 1;
  Json xs = Json::array(), ys = Json::array();
  for (size_t i = 0; i < n; i += stride) {
    const size_t k = (i + stride >= n) ? n - 1 : i;  // the last point is always kept
    xs.push_back(x[k]);
    ys.push_back(std::isfinite(y[k]) ? Json(y[k]) : Json());
    if (k == n - 1) break;
  }
  return {{"label", label}, {"x", xs}, {"y", ys}, {"color", color}, {"dash", dash}};
}

// The per-scene training curves: one chart per key, every run of the scene a series.
struct Curve {
  const char* key;
  const char* title;
  const char* y_label;
  bool log;
};
const std::vector<Curve>& TrainingCurves() {
  static const std::vector<Curve> kCurves = {
      {"probe_psnr", "probe PSNR (test view during training)", "dB", false},
      {"loss", "training loss", "loss (log)", true}};
  return kCurves;
}

// A run's telemetry, read leniently (the run may still be writing it); nullopt when there is
// none. Both are named in `notes`.
std::optional<Series> ReadRunTelemetry(const RunRecord& r, const std::string& scene_key,
                                       std::vector<std::string>* notes) {
  const std::string path = (fs::path(r.path).parent_path() / "telemetry.jsonl").string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    notes->push_back("no telemetry.jsonl for " + RunLabel(r) + " on " + scene_key);
    return std::nullopt;
  }
  TelemetryReadOptions options;
  options.bad_lines = BadTelemetryLines::kSkip;
  TelemetryFile file;
  try {
    file = ReadTelemetryFile(path, options);
  } catch (const FileError& e) {
    notes->push_back(e.what());
    return std::nullopt;
  }
  if (file.bad_lines > 0)
    notes->push_back(fmt::format("{}: {} malformed line(s) skipped", path, file.bad_lines));
  return TelemetrySeriesOf(file.records);
}

// The controller panels (reports/telemetry_panels.h) that a run's ctrl_* keys fill, in the
// list's order, each with its keys in natural order; keys of no panel go to a last one.
std::vector<std::pair<std::string, std::vector<std::string>>> ControllerPanels(
    const Series& series) {
  std::vector<std::string> ctrl_keys;
  for (const auto& [key, s] : series)
    if (key.rfind("ctrl_", 0) == 0) ctrl_keys.push_back(key);
  std::vector<std::pair<std::string, std::vector<std::string>>> panels;
  if (ctrl_keys.empty()) return panels;
  std::sort(ctrl_keys.begin(), ctrl_keys.end(), NaturalLess);
  std::set<std::string> used;
  for (const TelemetryPanelSpec& p : StandardTelemetryPanels()) {
    if (!p.controller) continue;
    std::vector<std::string> keys;
    for (const std::string& k : ctrl_keys) {
      const bool match = *p.prefix ? k.rfind(p.prefix, 0) == 0
                                   : std::find(p.keys.begin(), p.keys.end(), k) != p.keys.end();
      if (match) keys.push_back(k);
    }
    for (const std::string& k : keys) used.insert(k);
    if (!keys.empty()) panels.push_back({p.title, keys});
  }
  std::vector<std::string> rest;
  for (const std::string& k : ctrl_keys)
    if (!used.count(k)) rest.push_back(k);
  if (!rest.empty()) panels.push_back({"other controller keys", rest});
  return panels;
}

// Controller charts of a scene: one per (method, panel), the method's seeds overlaid.
struct ControllerChart {
  std::string method, title;
  Json series = Json::array();
};

// Adds run r's controller series to its method's charts (colour = key, dash = seed).
void AddControllerSeries(const RunRecord& r, const Series& series, int dash, int max_points,
                         std::vector<ControllerChart>* controller) {
  // Named references, not a structured binding: the lambda below uses them, and clang before
  // 16 refuses to capture structured bindings (the fuzz build uses clang 14).
  for (const auto& panel : ControllerPanels(series)) {
    const std::string& title = panel.first;
    const std::vector<std::string>& keys = panel.second;
    auto chart = std::find_if(
        controller->begin(), controller->end(),
        [&](const ControllerChart& c) { return c.method == r.method && c.title == title; });
    if (chart == controller->end())
      chart =
          controller->insert(controller->end(), ControllerChart{r.method, title, Json::array()});
    for (size_t k = 0; k < keys.size(); ++k) {
      const TelemetrySeries& s = series.at(keys[k]);
      chart->series.push_back(SeriesJson(keys[k] + " s" + std::to_string(r.seed), s.steps, s.values,
                                         max_points, static_cast<int>(k), dash));
    }
  }
}

// One scene's curves and controller charts, appended to data["curves"] and data["controller"].
// `order` is the method display order (the colour of a method).
void AddSceneCharts(const std::string& scene_key, std::vector<const RunRecord*> runs,
                    const std::vector<std::string>& order, int max_points, Json* data,
                    std::vector<std::string>* notes) {
  auto rank = [&](const std::string& m) {
    return std::find(order.begin(), order.end(), m) - order.begin();
  };
  std::sort(runs.begin(), runs.end(), [&](const RunRecord* a, const RunRecord* b) {
    return std::make_pair(rank(a->method), a->seed) < std::make_pair(rank(b->method), b->seed);
  });
  std::map<std::string, Json> curves;  // curve key -> series list
  std::vector<ControllerChart> controller;
  std::map<std::string, int> seed_ordinal;  // method -> seeds seen so far (the dash pattern)
  for (const RunRecord* r : runs) {
    const int color = static_cast<int>(rank(r->method));
    const int dash = seed_ordinal[r->method]++;
    const std::optional<Series> series = ReadRunTelemetry(*r, scene_key, notes);
    if (!series) continue;
    for (const Curve& c : TrainingCurves()) {
      auto it = series->find(c.key);
      if (it == series->end()) continue;
      if (!curves.count(c.key)) curves[c.key] = Json::array();
      curves[c.key].push_back(
          SeriesJson(RunLabel(*r), it->second.steps, it->second.values, max_points, color, dash));
    }
    AddControllerSeries(*r, *series, dash, max_points, &controller);
  }
  for (const ControllerChart& c : controller)
    (*data)["controller"].push_back({{"title", c.method + " on " + scene_key + ": " + c.title},
                                     {"log", false},
                                     {"y_label", "value"},
                                     {"series", c.series}});
  for (const Curve& c : TrainingCurves()) {
    if (!curves.count(c.key)) continue;
    (*data)["curves"].push_back({{"title", scene_key + ": " + c.title},
                                 {"log", c.log},
                                 {"y_label", c.y_label},
                                 {"series", curves[c.key]}});
  }
}

}  // namespace

Json ChartData(const Table& table1, const Table& table2, const std::vector<RunRecord>& records,
               int max_curve_points, std::vector<std::string>* notes) {
  Json data = {{"bars", Json::array()}, {"curves", Json::array()}, {"controller", Json::array()}};
  for (const Json& c : BarCharts(table1, "Table I")) data["bars"].push_back(c);
  for (const Json& c : BarCharts(table2, "Table II")) data["bars"].push_back(c);
  std::map<std::string, std::vector<const RunRecord*>> scenes;
  for (const RunRecord& r : records) scenes[SceneKey(r)].push_back(&r);
  const std::vector<std::string> order = MethodOrder(records);
  for (const auto& [scene_key, runs] : scenes)
    AddSceneCharts(scene_key, runs, order, max_curve_points, &data, notes);
  return data;
}

}  // namespace wsnerf::html
