#include "reports/regress.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

#include <fmt/format.h>

#include "core/error.h"
#include "metrics/metric_registry.h"

namespace wsnerf {
namespace {

constexpr const char* kFormat = "wsnerf-regress-baseline";
constexpr int kVersion = 1;

std::string Family(const std::string& metric) { return metric.substr(0, metric.find('_')); }

bool KnownToleranceKey(const std::string& key) {
  for (const MetricInfo& info : MetricRegistry())
    if (key == info.name || key == Family(info.name)) return true;
  return false;
}

// Direction from the registry; nullopt for metrics it does not know (onnx:FILE and the like).
std::optional<bool> Direction(const std::string& metric) {
  for (const MetricInfo& info : MetricRegistry())
    if (info.name == metric) return info.direction == MetricDirection::kHigherIsBetter;
  return std::nullopt;
}

double ParseNumber(const std::string& text, const std::string& what) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  WSNERF_USER_CHECK(used == text.size() && !text.empty() && std::isfinite(v), what,
                    ": expected a number, got '", text, "'");
  return v;
}

void CheckTolerances(const Tolerances& tolerances, const std::string& where) {
  for (const auto& [key, value] : tolerances) {
    const std::string metric = key.rfind("scene.", 0) == 0 ? key.substr(6) : key;
    WSNERF_USER_CHECK(KnownToleranceKey(metric), where, ": unknown tolerance key '", key,
                      "' (a metric name or family: psnr, ssim, lpips, niqe, arniqa, optionally "
                      "prefixed 'scene.')");
    WSNERF_USER_CHECK(std::isfinite(value) && value >= 0, where, ": tolerance '", key,
                      "' must be a finite number >= 0, got ", value);
  }
}

std::string FormatValue(const std::optional<double>& v) {
  return v ? fmt::format("{:.6g}", *v) : std::string("-");
}

}  // namespace

Tolerances ParseTolerances(const std::string& text, const std::string& option) {
  Tolerances out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    start = end + 1;
    if (item.empty()) {
      if (end == text.size()) break;
      throw UserError(option + ": empty entry in '" + text + "' (expected key=value,...)");
    }
    const size_t eq = item.find('=');
    WSNERF_USER_CHECK(eq != std::string::npos && eq > 0, option, ": '", item,
                      "' is not key=value (e.g. psnr=0.2,ssim=0.01)");
    const std::string key = item.substr(0, eq);
    out[key] = ParseNumber(item.substr(eq + 1), option + " " + key);
  }
  CheckTolerances(out, option);
  return out;
}

double ToleranceFor(const Tolerances& tolerances, const std::string& metric, bool scene_cell) {
  std::vector<std::string> keys;
  if (scene_cell) keys = {"scene." + metric, "scene." + Family(metric)};
  keys.push_back(metric);
  keys.push_back(Family(metric));
  for (const std::string& key : keys) {
    auto it = tolerances.find(key);
    if (it != tolerances.end()) return it->second;
  }
  return 0.0;
}

Requirement ParseRequirement(const std::string& text) {
  const std::string hint =
      "requirement '" + text + "': expected A>B:metric[@dataset][+margin], e.g. "
      "sharp-oracle>nerf:psnr@motion";
  Requirement r;
  r.text = text;
  const size_t gt = text.find('>');
  const size_t colon = text.find(':', gt == std::string::npos ? 0 : gt);
  WSNERF_USER_CHECK(gt != std::string::npos && colon != std::string::npos && gt > 0 &&
                        colon > gt + 1,
                    hint);
  r.better = text.substr(0, gt);
  r.worse = text.substr(gt + 1, colon - gt - 1);
  std::string rest = text.substr(colon + 1);
  const size_t plus = rest.find('+');
  if (plus != std::string::npos) {
    r.margin = ParseNumber(rest.substr(plus + 1), "requirement '" + text + "' margin");
    WSNERF_USER_CHECK(r.margin >= 0, "requirement '", text, "': margin must be >= 0");
    rest = rest.substr(0, plus);
  }
  const size_t at = rest.find('@');
  if (at != std::string::npos) {
    r.dataset = rest.substr(at + 1);
    rest = rest.substr(0, at);
    WSNERF_USER_CHECK(!r.dataset.empty(), hint);
  }
  r.metric = rest;
  WSNERF_USER_CHECK(!r.metric.empty() && r.better != r.worse, hint);
  WSNERF_USER_CHECK(Direction(r.metric).has_value(), "requirement '", text, "': unknown metric '",
                    r.metric, "'");
  return r;
}

double BaselineCell::Mean() const {
  double sum = 0;
  for (const auto& [seed, v] : values) {
    (void)seed;
    sum += v;
  }
  return values.empty() ? 0.0 : sum / static_cast<double>(values.size());
}

std::string BaselineCell::Key() const {
  return method + " | " + dataset + " | " + (scene.empty() ? "(all scenes)" : scene) + " | " +
         metric;
}

std::vector<BaselineCell> BuildCells(const std::vector<RunRecord>& records) {
  // (method, dataset, metric) -> seed -> scene -> value
  std::map<std::tuple<std::string, std::string, std::string>,
           std::map<uint64_t, std::map<std::string, double>>>
      table;
  for (const RunRecord& r : records) {
    for (auto it = r.mean.begin(); it != r.mean.end(); ++it) {
      if (!it.value().is_number() || !Direction(it.key())) continue;
      table[{r.method, r.dataset, it.key()}][r.seed][r.scene] = it.value().get<double>();
    }
  }
  std::vector<BaselineCell> cells;
  for (const auto& [key, by_seed] : table) {
    const auto& [method, dataset, metric] = key;
    BaselineCell cell{method, dataset, "", metric, *Direction(metric), {}, 0};
    std::map<std::string, BaselineCell> scenes;
    for (const auto& [seed, by_scene] : by_seed) {
      double sum = 0;
      for (const auto& [scene, v] : by_scene) {
        sum += v;
        BaselineCell& s = scenes[scene];
        s.method = method;
        s.dataset = dataset;
        s.scene = scene;
        s.metric = metric;
        s.higher_is_better = cell.higher_is_better;
        s.scenes = 1;
        s.values[seed] = v;
      }
      cell.values[seed] = sum / static_cast<double>(by_scene.size());
      cell.scenes = std::max(cell.scenes, static_cast<int>(by_scene.size()));
    }
    cells.push_back(cell);
    for (auto& [scene, s] : scenes) {
      (void)scene;
      cells.push_back(s);
    }
  }
  return cells;
}

Json BaselineToJson(const Baseline& baseline) {
  Json cells = Json::array();
  for (const BaselineCell& c : baseline.cells) {
    Json values = Json::object();
    std::vector<uint64_t> seeds;
    for (const auto& [seed, v] : c.values) {
      values[std::to_string(seed)] = v;
      seeds.push_back(seed);
    }
    cells.push_back({{"method", c.method}, {"dataset", c.dataset}, {"scene", c.scene},
                     {"metric", c.metric}, {"better", c.higher_is_better ? "higher" : "lower"},
                     {"seeds", seeds}, {"values", values}, {"mean", c.Mean()},
                     {"scenes", c.scenes}});
  }
  Json tolerances = Json::object();
  for (const auto& [k, v] : baseline.tolerances) tolerances[k] = v;
  return {{"format", kFormat},
          {"version", kVersion},
          {"source", baseline.source},
          {"tolerances", tolerances},
          {"requirements", baseline.requirements},
          {"cells", cells}};
}

Baseline ReadBaseline(const std::string& path) {
  const Json j = ReadJsonFile(path);
  WSNERF_FILE_CHECK(j.is_object() && j.value("format", "") == kFormat, path,
                    "field 'format' must be \"", kFormat, "\" (write one with wsnerf regress "
                    "--write-baseline)");
  WSNERF_FILE_CHECK(j.contains("version") && j["version"].is_number_integer() &&
                        j["version"].get<int>() == kVersion,
                    path, "field 'version' must be ", kVersion);
  Baseline b;
  b.source = j.value("source", Json());
  if (j.contains("tolerances")) {
    WSNERF_FILE_CHECK(j["tolerances"].is_object(), path, "field 'tolerances' must be an object");
    for (auto it = j["tolerances"].begin(); it != j["tolerances"].end(); ++it) {
      WSNERF_FILE_CHECK(it.value().is_number(), path, "field 'tolerances.", it.key(),
                        "' must be a number");
      b.tolerances[it.key()] = it.value().get<double>();
    }
    try {
      CheckTolerances(b.tolerances, "tolerances");
    } catch (const UserError& e) {
      throw FileError(path, e.what());
    }
  }
  if (j.contains("requirements")) {
    WSNERF_FILE_CHECK(j["requirements"].is_array(), path, "field 'requirements' must be an array");
    for (const Json& r : j["requirements"]) {
      WSNERF_FILE_CHECK(r.is_string(), path, "field 'requirements' must hold strings");
      try {
        ParseRequirement(r.get<std::string>());
      } catch (const UserError& e) {
        throw FileError(path, e.what());
      }
      b.requirements.push_back(r.get<std::string>());
    }
  }
  WSNERF_FILE_CHECK(j.contains("cells") && j["cells"].is_array(), path,
                    "field 'cells' is missing or not an array");
  for (size_t i = 0; i < j["cells"].size(); ++i) {
    const Json& c = j["cells"][i];
    const std::string where = "cells[" + std::to_string(i) + "]";
    WSNERF_FILE_CHECK(c.is_object(), path, where, " is not an object");
    BaselineCell cell;
    for (auto [key, out] : {std::pair<const char*, std::string*>{"method", &cell.method},
                            {"dataset", &cell.dataset}, {"scene", &cell.scene},
                            {"metric", &cell.metric}}) {
      WSNERF_FILE_CHECK(c.contains(key) && c[key].is_string(), path, "field '", where, ".", key,
                        "' is missing or not a string");
      *out = c[key].get<std::string>();
    }
    const std::string better = c.value("better", "");
    WSNERF_FILE_CHECK(better == "higher" || better == "lower", path, "field '", where,
                      ".better' must be \"higher\" or \"lower\"");
    cell.higher_is_better = better == "higher";
    WSNERF_FILE_CHECK(c.contains("values") && c["values"].is_object() && !c["values"].empty(),
                      path, "field '", where, ".values' must be a non-empty {seed: value} object");
    for (auto it = c["values"].begin(); it != c["values"].end(); ++it) {
      const std::string& seed = it.key();
      WSNERF_FILE_CHECK(!seed.empty() && seed.find_first_not_of("0123456789") == std::string::npos &&
                            it.value().is_number(),
                        path, "field '", where, ".values.", seed,
                        "': keys must be seeds and values numbers");
      cell.values[std::stoull(seed)] = it.value().get<double>();
    }
    cell.scenes = c.value("scenes", 0);
    b.cells.push_back(cell);
  }
  return b;
}

void WriteBaseline(const std::string& path, const Baseline& baseline) {
  WriteJsonFile(path, BaselineToJson(baseline));
}

void RegressOptions::Check() const {
  CheckTolerances(tolerances, "--tol");
  for (const std::string& r : requirements) ParseRequirement(r);
}

namespace {

using CellsByKey = std::map<std::string, const BaselineCell*>;

// A baseline cell against the results' cell of the same key, like for like: the seeds of the
// baseline that the results have too.
CellComparison CompareCell(const BaselineCell& base, const CellsByKey& now_by_key,
                           const Tolerances& tolerances, bool allow_missing) {
  CellComparison cmp{base.Key(),  base.method,  base.dataset, base.scene,
                     base.metric, {},           std::nullopt, std::nullopt,
                     0,           Verdict::kOk, false};
  cmp.tolerance = ToleranceFor(tolerances, base.metric, !base.scene.empty());
  auto it = now_by_key.find(cmp.key);
  double b = 0, n = 0;
  if (it != now_by_key.end()) {
    for (const auto& [seed, v] : base.values) {
      auto nv = it->second->values.find(seed);
      if (nv == it->second->values.end()) continue;
      cmp.seeds.push_back(seed);
      b += v;
      n += nv->second;
    }
  }
  if (cmp.seeds.size() < base.values.size()) {
    // A baseline seed the results lack is missing, even when other seeds compare.
    cmp.verdict = Verdict::kMissing;
    cmp.baseline = base.Mean();
    cmp.failed = !allow_missing;
    if (!cmp.seeds.empty()) {
      cmp.now = n / static_cast<double>(cmp.seeds.size());
    }
  } else {
    cmp.baseline = b / static_cast<double>(cmp.seeds.size());
    cmp.now = n / static_cast<double>(cmp.seeds.size());
    const double gain = (base.higher_is_better ? 1.0 : -1.0) * (*cmp.now - *cmp.baseline);
    cmp.verdict = gain < -cmp.tolerance  ? Verdict::kWorse
                  : gain > cmp.tolerance ? Verdict::kBetter
                                         : Verdict::kOk;
    cmp.failed = cmp.verdict == Verdict::kWorse;
  }
  return cmp;
}

// A results' cell the baseline does not have.
CellComparison NewCell(const BaselineCell& c) {
  CellComparison cmp{c.Key(),      c.method, c.dataset, c.scene,       c.metric, {},
                     std::nullopt, c.Mean(), 0,         Verdict::kNew, false};
  for (const auto& [seed, v] : c.values) {
    (void)v;
    cmp.seeds.push_back(seed);
  }
  return cmp;
}

// One must-beat requirement, on every dataset whose results have both methods.
void CheckRequirement(const std::string& text, const std::vector<BaselineCell>& now_cells,
                      const CellsByKey& now_by_key, RegressReport* report) {
  const Requirement req = ParseRequirement(text);
  std::set<std::string> datasets;
  for (const BaselineCell& c : now_cells)
    if (c.scene.empty() && c.metric == req.metric && c.method == req.better &&
        (req.dataset.empty() || c.dataset == req.dataset))
      datasets.insert(c.dataset);
  bool any = false;
  for (const std::string& dataset : datasets) {
    RequirementCheck check{text, dataset, std::nullopt, std::nullopt, false, ""};
    auto key = [&](const std::string& method) {
      BaselineCell cell;
      cell.method = method;
      cell.dataset = dataset;
      cell.metric = req.metric;
      return cell.Key();
    };
    auto a = now_by_key.find(key(req.better));
    auto b = now_by_key.find(key(req.worse));
    if (b == now_by_key.end()) continue;  // B not run on this dataset: nothing to compare
    any = true;
    check.better_value = a->second->Mean();
    check.worse_value = b->second->Mean();
    const double gain =
        (a->second->higher_is_better ? 1.0 : -1.0) * (*check.better_value - *check.worse_value);
    check.passed = gain > req.margin;
    check.message =
        fmt::format("{} {} {} {} {} (by {:+.6g}, needs > {:g})", req.better,
                    FormatValue(check.better_value), check.passed ? "beats" : "does NOT beat",
                    req.worse, FormatValue(check.worse_value), gain, req.margin);
    report->failures += !check.passed;
    report->requirements.push_back(check);
  }
  if (!any) {
    // A must-beat guard that cannot be evaluated must not pass silently.
    RequirementCheck check{
        text,
        req.dataset,
        std::nullopt,
        std::nullopt,
        false,
        "no dataset has both " + req.better + " and " + req.worse + " with " + req.metric};
    report->failures += 1;
    report->requirements.push_back(check);
  }
}

}  // namespace

RegressReport Regress(const Baseline& baseline, const std::vector<RunRecord>& records,
                      const RegressOptions& options) {
  options.Check();
  Tolerances tolerances = baseline.tolerances;
  for (const auto& [k, v] : options.tolerances) tolerances[k] = v;
  const std::vector<BaselineCell> now_cells = BuildCells(records);
  CellsByKey now_by_key;
  for (const BaselineCell& c : now_cells) now_by_key[c.Key()] = &c;

  RegressReport report;
  std::set<std::string> seen;
  for (const BaselineCell& base : baseline.cells) {
    const CellComparison cmp = CompareCell(base, now_by_key, tolerances, options.allow_missing);
    seen.insert(cmp.key);
    report.failures += cmp.failed;
    report.cells.push_back(cmp);
  }
  for (const BaselineCell& c : now_cells)
    if (!seen.count(c.Key())) report.cells.push_back(NewCell(c));

  std::vector<std::string> requirements = baseline.requirements;
  for (const std::string& r : options.requirements)
    if (std::find(requirements.begin(), requirements.end(), r) == requirements.end())
      requirements.push_back(r);
  for (const std::string& text : requirements)
    CheckRequirement(text, now_cells, now_by_key, &report);
  return report;
}

const char* VerdictName(Verdict verdict) {
  return EnumName(verdict);
}

std::string RegressReport::Text() const {
  std::string out = fmt::format("{:<8} {:<16} {:<24} {:<10} {:<14} {:>12} {:>12} {:>11} {:>8}\n",
                                "verdict", "metric", "method", "dataset", "scene", "baseline",
                                "now", "delta", "tol");
  int unchanged = 0, compared = 0;
  for (const CellComparison& c : cells) {
    if (c.verdict != Verdict::kNew && c.verdict != Verdict::kMissing) ++compared;
    const bool moved = !c.baseline || !c.now || *c.baseline != *c.now;
    if (!moved && !c.failed) {
      ++unchanged;
      continue;
    }
    const std::string delta =
        c.baseline && c.now ? fmt::format("{:+.4g}", *c.now - *c.baseline) : std::string("-");
    out += fmt::format("{:<8} {:<16} {:<24} {:<10} {:<14} {:>12} {:>12} {:>11} {:>8.4g}\n",
                       VerdictName(c.verdict), c.metric, c.method, c.dataset,
                       c.scene.empty() ? "(all)" : c.scene, FormatValue(c.baseline),
                       FormatValue(c.now), delta, c.tolerance);
  }
  for (const RequirementCheck& r : requirements) {
    out += fmt::format("{:<8} require {}{}: {}\n", r.passed ? "ok" : "FAILED", r.text,
                       r.dataset.empty() ? "" : " on " + r.dataset, r.message);
  }
  out += fmt::format("{} cells compared, {} unchanged; {} requirement check(s); {}\n", compared,
                     unchanged, requirements.size(),
                     failures == 0 ? "PASSED" : fmt::format("FAILED ({} failure(s))", failures));
  return out;
}

Json RegressReport::ToJson() const {
  auto opt = [](const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); };
  Json cells_json = Json::array();
  for (const CellComparison& c : cells)
    cells_json.push_back({{"method", c.method}, {"dataset", c.dataset}, {"scene", c.scene},
                          {"metric", c.metric}, {"seeds", c.seeds}, {"baseline", opt(c.baseline)},
                          {"now", opt(c.now)}, {"tolerance", c.tolerance},
                          {"verdict", VerdictName(c.verdict)}, {"failed", c.failed}});
  Json reqs = Json::array();
  for (const RequirementCheck& r : requirements)
    reqs.push_back({{"requirement", r.text}, {"dataset", r.dataset},
                    {"better", opt(r.better_value)}, {"worse", opt(r.worse_value)},
                    {"passed", r.passed}, {"message", r.message}});
  return {{"passed", Passed()}, {"failures", failures}, {"cells", cells_json},
          {"requirements", reqs}};
}

}  // namespace wsnerf
