#include "reports/html_report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "datasets/scene_io.h"
#include "metrics/metric_registry.h"
#include "reports/tables.h"

// Defined in the source that reports/CMakeLists.txt generates from
// reports/vendor/chartjs/chart.umd.min.js at build time.
extern const char kWsnerfChartJs[];
extern const unsigned long kWsnerfChartJsSize;

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// --- Metric conventions (shared with reports/tables.cc) ---------------------------------------

std::string Arrow(const std::string& metric) { return HigherIsBetter(metric) ? "↑" : "↓"; }

struct FlatColumn {
  std::string group, metric;
};

std::vector<FlatColumn> FlatColumns(const TableSpec& spec) {
  std::vector<FlatColumn> flat;
  for (const ColumnGroup& g : spec.groups)
    for (const std::string& m : g.metrics) flat.push_back({g.name, m});
  return flat;
}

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

// --- HTML pieces -------------------------------------------------------------------------------

constexpr const char* kDagger = "†";

std::string TableHeader(const TableSpec& spec, const std::string& first) {
  std::string html = "<thead><tr><th rowspan=\"2\">" + HtmlEscape(first) + "</th>";
  for (const ColumnGroup& g : spec.groups)
    html += fmt::format("<th colspan=\"{}\" class=\"group\">{}</th>", g.metrics.size(),
                        HtmlEscape(GroupTitle(g.name)));
  html += "</tr><tr>";
  for (const ColumnGroup& g : spec.groups)
    for (const std::string& m : g.metrics)
      html += "<th title=\"" + HtmlEscape(m) + "\">" + HtmlEscape(ShortName(m) + Arrow(m)) + "</th>";
  return html + "</tr></thead>";
}

std::string CellHtml(const Cell& cell, const std::string& metric, bool best) {
  if (cell.absent) return "<td class=\"absent\" title=\"the metric's weights were not available\">absent</td>";
  if (cell.Empty() && cell.failed > 0)
    return "<td class=\"missing failed\" title=\"the job(s) failed: see the notes\">failed</td>";
  if (cell.Empty()) return "<td class=\"missing\" title=\"no run\">-</td>";
  const int d = Decimals(metric);
  std::string text = fmt::format("{:.{}f}", cell.mean, d);
  if (cell.seeds >= 2) text += fmt::format(" ± {:.{}f} <span class=\"n\">(n={})</span>", cell.std, d, cell.seeds);
  if (cell.NotSignificant()) text += "<span class=\"dagger\">" + std::string(kDagger) + "</span>";
  std::string title = fmt::format("{} seed(s), {} scene(s) per seed", cell.seeds, cell.scenes);
  if (cell.reference) title += "; reference of the paired test";
  if (cell.p_value) title += fmt::format("; paired test vs reference: p = {:.3g} over {} pair(s)", *cell.p_value, cell.pairs);
  std::string cls;
  if (best) cls += " best";
  if (cell.NotSignificant()) cls += " ns";
  if (cell.reference) cls += " ref";
  if (best) text = "<strong>" + text + "</strong>";
  return "<td class=\"num" + cls + "\" title=\"" + HtmlEscape(title) + "\">" + text + "</td>";
}

std::string OursTableHtml(const Table& table, const std::string& id) {
  const std::vector<FlatColumn> flat = FlatColumns(table.spec);
  const std::vector<int> best = BestRows(table);
  std::string html = "<table id=\"" + id + "\" class=\"results\"><caption>Ours: mean ± std over "
                     "seeds (n = seeds), best in bold</caption>" +
                     TableHeader(table.spec, "method") + "<tbody>";
  if (table.rows.empty())
    html += fmt::format("<tr><td colspan=\"{}\">(no runs found)</td></tr>", flat.size() + 1);
  for (size_t r = 0; r < table.rows.size(); ++r) {
    html += "<tr><th class=\"row\">" + HtmlEscape(table.rows[r]) + "</th>";
    for (size_t c = 0; c < flat.size(); ++c)
      html += CellHtml(table.cells[r][c], flat[c].metric,
                       best[c] == static_cast<int>(r) && table.rows.size() > 1);
    html += "</tr>";
  }
  return html + "</tbody></table>";
}

// The paper's row order (the JSON object's keys come back sorted); rows not listed follow.
std::string PaperTableHtml(const Table& table, const Json& paper, const std::string& id) {
  const Json& rows = paper[table.spec.paper_key];
  std::string html = "<table id=\"" + id + "\" class=\"paper\"><caption>The paper, as printed "
                     "(BlurRF data: compare orderings, not values)</caption>" +
                     TableHeader(table.spec, "paper row (ours)") + "<tbody>";
  for (const std::string& name : PaperRowOrder(rows, table.spec.paper_key)) {
    const Json& row = rows[name];
    std::string ours;  // a native and an external run of one method share a paper row
    for (const std::string& method : table.rows)
      if (PaperRowName(method, table.spec.paper_key) == name)
        ours += (ours.empty() ? "" : ", ") + method;
    html += "<tr><th class=\"row\">" + HtmlEscape(name) +
            (ours.empty() ? "" : " <span class=\"n\">(" + HtmlEscape(ours) + ")</span>") + "</th>";
    for (const ColumnGroup& g : table.spec.groups) {
      const Json values = row.is_object() && row.contains(g.name) ? row[g.name] : Json();
      for (size_t k = 0; k < g.metrics.size(); ++k) {
        if (values.is_array() && k < values.size() && values[k].is_number())
          html += "<td class=\"num\">" + fmt::format("{:.{}f}", values[k].get<double>(), Decimals(g.metrics[k])) + "</td>";
        else
          html += "<td class=\"missing\">-</td>";
      }
    }
    html += "</tr>";
  }
  return html + "</tbody></table>";
}

std::string FormatNumber(const Json& value, const std::string& metric) {
  if (value.is_number()) return fmt::format("{:.{}f}", value.get<double>(), Decimals(metric));
  if (value.is_string()) return value.get<std::string>();
  return "-";
}

// Every (dataset, scene, method, seed): the per-scene table keeps every seed.
std::string PerRunTableHtml(const std::vector<RunRecord>& records) {
  std::set<std::string> metrics;
  for (const RunRecord& r : records)
    for (auto it = r.mean.begin(); it != r.mean.end(); ++it) metrics.insert(it.key());
  std::vector<const RunRecord*> sorted;
  for (const RunRecord& r : records) sorted.push_back(&r);
  std::sort(sorted.begin(), sorted.end(), [](const RunRecord* a, const RunRecord* b) {
    return std::tie(a->dataset, a->scene, a->method, a->seed) <
           std::tie(b->dataset, b->scene, b->method, b->seed);
  });
  std::string html = "<table id=\"per-run\" class=\"results\"><thead><tr><th>dataset</th><th>scene"
                     "</th><th>method</th><th>seed</th>";
  for (const std::string& m : metrics) html += "<th>" + HtmlEscape(m) + "</th>";
  html += "<th>train s</th><th>rays/s</th><th>peak MB</th></tr></thead><tbody>";
  for (const RunRecord* r : sorted) {
    html += "<tr><td>" + HtmlEscape(r->dataset) + "</td><td>" + HtmlEscape(r->scene) + "</td><td>" +
            HtmlEscape(r->method) + "</td><td class=\"num\">" + std::to_string(r->seed) + "</td>";
    for (const std::string& m : metrics)
      html += "<td class=\"num\">" + HtmlEscape(FormatNumber(r->mean.contains(m) ? r->mean[m] : Json(), m)) + "</td>";
    const Json timings = r->results.contains("timings") && r->results["timings"].is_object()
                             ? r->results["timings"] : Json::object();
    auto timing = [&](const char* key, double scale, int decimals) {
      if (!timings.contains(key) || !timings[key].is_number()) return std::string("-");
      return fmt::format("{:.{}f}", timings[key].get<double>() * scale, decimals);
    };
    html += "<td class=\"num\">" + timing("train_seconds", 1, 1) + "</td><td class=\"num\">" +
            timing("rays_per_second", 1, 0) + "</td><td class=\"num\">" +
            timing("peak_memory_bytes", 1.0 / (1 << 20), 0) + "</td></tr>";
  }
  return html + "</tbody></table>";
}

// --- Chart data ---------------------------------------------------------------------------------

Json BarCharts(const Table& table, const std::string& table_label) {
  Json charts = Json::array();
  const std::vector<FlatColumn> flat = FlatColumns(table.spec);
  for (size_t c = 0; c < flat.size(); ++c) {
    Json methods = Json::array(), means = Json::array(), stds = Json::array(), seeds = Json::array();
    bool any = false;
    for (size_t r = 0; r < table.rows.size(); ++r) {
      const Cell& cell = table.cells[r][c];
      if (cell.Empty() || cell.absent) continue;
      any = true;
      methods.push_back(table.rows[r]);
      means.push_back(cell.mean);
      stds.push_back(cell.std);
      Json points = Json::array();
      for (const auto& [seed, value] : SeedMeans(cell)) points.push_back({{"seed", seed}, {"value", value}});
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

// One run's telemetry.jsonl: key -> (steps, values); NaN (JSON null) kept as null. Malformed
// lines (a run still writing its last line) are skipped and counted.
struct Telemetry {
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> series;
  int bad_lines = 0;
};

Telemetry ReadTelemetryFile(const std::string& path) {
  Telemetry t;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    Json j;
    try {
      j = Json::parse(line);
    } catch (const std::exception&) {
      ++t.bad_lines;
      continue;
    }
    if (!j.is_object() || !j.contains("step") || !j["step"].is_number()) {
      ++t.bad_lines;
      continue;
    }
    const double step = j["step"].get<double>();
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "step") continue;
      double v;
      if (it.value().is_number()) v = it.value().get<double>();
      else if (it.value().is_boolean()) v = it.value().get<bool>() ? 1 : 0;
      else if (it.value().is_null()) v = std::nan("");
      else continue;
      auto& s = t.series[it.key()];
      s.first.push_back(step);
      s.second.push_back(v);
    }
  }
  return t;
}

// `color` and `dash` pick the line's colour and dash pattern in the page (method and seed).
Json SeriesJson(const std::string& label, const std::vector<double>& x, const std::vector<double>& y,
                int max_points, int color, int dash) {
  const size_t n = x.size();
  const size_t stride = max_points > 0 && n > static_cast<size_t>(max_points) ? (n + max_points - 1) / max_points : 1;
  Json xs = Json::array(), ys = Json::array();
  for (size_t i = 0; i < n; i += stride) {
    const size_t k = (i + stride >= n) ? n - 1 : i;  // the last point is always kept
    xs.push_back(x[k]);
    ys.push_back(std::isfinite(y[k]) ? Json(y[k]) : Json());
    if (k == n - 1) break;
  }
  return {{"label", label}, {"x", xs}, {"y", ys}, {"color", color}, {"dash", dash}};
}

// Standard groups of controller keys (as `wsnerf plot` draws them); the rest go to "other".
struct ControllerPanel {
  const char* title;
  std::vector<std::string> keys;
  const char* prefix;
};
const std::vector<ControllerPanel>& ControllerPanels() {
  static const std::vector<ControllerPanel> kPanels = {
      {"confidence and damping", {"ctrl_confidence", "ctrl_damp"}, ""},
      {"routing weights", {}, "ctrl_route_"},
      {"reward", {"ctrl_reward", "ctrl_reward_ema", "ctrl_reward_var"}, ""},
      {"mask / gate / offset", {"ctrl_mask_mean", "ctrl_gate_mean", "ctrl_offset"}, ""},
  };
  return kPanels;
}

// Natural order: ctrl_route_2 before ctrl_route_10.
bool NaturalLess(const std::string& a, const std::string& b) {
  const size_t ia = a.find_last_not_of("0123456789") + 1, ib = b.find_last_not_of("0123456789") + 1;
  if (a.substr(0, ia) == b.substr(0, ib) && ia < a.size() && ib < b.size())
    return std::stoull(a.substr(ia)) < std::stoull(b.substr(ib));
  return a < b;
}

std::string RunLabel(const RunRecord& r) { return r.method + " s" + std::to_string(r.seed); }

std::string SceneKey(const RunRecord& r) { return r.dataset + "/" + r.scene; }

// Method display order: Table I's rows (first appearance), then the ablation variants.
std::vector<std::string> MethodOrder(const std::vector<RunRecord>& records) {
  std::vector<std::string> plain, variants;
  for (const RunRecord& r : records) {
    auto& list = r.method.find('/') == std::string::npos ? plain : variants;
    if (std::find(list.begin(), list.end(), r.method) == list.end()) list.push_back(r.method);
  }
  plain.insert(plain.end(), variants.begin(), variants.end());
  return plain;
}

// --- Images ------------------------------------------------------------------------------------

std::string MimeType(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  return "";
}

std::string FindImage(const fs::path& folder, const std::string& stem) {
  std::error_code ec;
  for (const char* ext : {".png", ".jpg", ".jpeg", ".webp", ".exr"}) {
    const fs::path p = folder / (stem + ext);
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

// A grid cell: the image inlined, or why not.
std::string FigureHtml(const std::string& path, const std::string& caption, const HtmlReportOptions& options,
                       int* images) {
  std::string body;
  std::error_code ec;
  if (path.empty()) {
    body = "<div class=\"noimg\">none</div>";
  } else if (!fs::is_regular_file(path, ec)) {
    body = "<div class=\"noimg\">missing: " + HtmlEscape(path) + "</div>";
  } else if (MimeType(path).empty()) {
    body = "<div class=\"noimg\">not a web image: " + HtmlEscape(fs::path(path).filename().string()) + "</div>";
  } else if (fs::file_size(path, ec) > options.max_image_bytes) {
    body = "<div class=\"noimg\">too large to inline: " + HtmlEscape(path) + "</div>";
  } else {
    body = "<img alt=\"" + HtmlEscape(caption) + "\" title=\"" + HtmlEscape(path) + "\" src=\"data:" +
           MimeType(path) + ";base64," + Base64Encode(ReadFileToString(path)) + "\">";
    ++*images;
  }
  return "<figure>" + body + "<figcaption>" + HtmlEscape(caption) + "</figcaption></figure>";
}

// Per scene: rows = test views; columns = GT, the nearest blurry training view, each method's
// render (its lowest seed).
std::string ViewGridHtml(const std::vector<RunRecord>& records, const HtmlReportOptions& options,
                         std::vector<std::string>* notes, int* images) {
  if (options.max_views_per_scene <= 0) return "<p>Image grid disabled.</p>";
  const std::vector<std::string> methods = MethodOrder(records);
  std::map<std::string, std::map<std::string, const RunRecord*>> by_scene;  // scene -> method -> run
  for (const RunRecord& r : records) {
    const RunRecord*& slot = by_scene[SceneKey(r)][r.method];
    if (slot == nullptr || r.seed < slot->seed) slot = &r;
  }
  std::string html;
  for (const auto& [scene_key, runs] : by_scene) {
    const RunRecord& first = *runs.begin()->second;
    const std::string scene_dir = first.results.value("scene_dir", "");
    std::vector<std::string> names, gt, blurry;
    std::vector<std::string> blurry_names;
    bool scene_read = false;
    if (!scene_dir.empty()) {
      try {
        SceneReadOptions read;
        read.check_images = false;
        read.require_poses = false;
        const Scene scene = ReadScene(scene_dir, read);
        const std::vector<int> train = scene.TrainIndices();
        for (int i : scene.TestIndices()) {
          if (static_cast<int>(names.size()) >= options.max_views_per_scene) break;
          names.push_back(scene.views[i].name);
          gt.push_back(scene.ResolvePath(scene.views[i].image_path));
          int nearest = -1;
          for (int j : train)
            if (nearest < 0 || std::abs(j - i) < std::abs(nearest - i)) nearest = j;
          blurry.push_back(nearest < 0 ? "" : scene.ResolvePath(scene.views[nearest].image_path));
          blurry_names.push_back(nearest < 0 ? "" : scene.views[nearest].name);
        }
        scene_read = true;
      } catch (const std::exception& e) {
        notes->push_back("views of " + scene_key + ": scene folder " + scene_dir + " unreadable (" +
                         e.what() + "); renders only");
      }
    } else {
      notes->push_back("views of " + scene_key + ": results.json has no scene_dir; renders only");
    }
    if (!scene_read) {
      // The views the first run rendered.
      std::set<std::string> stems;
      std::error_code ec;
      const fs::path renders =
          fs::path(first.path).parent_path() / first.results.value("renders_dir", "renders/test");
      for (fs::directory_iterator it(renders, ec), end; !ec && it != end; it.increment(ec))
        if (!MimeType(it->path().string()).empty()) stems.insert(it->path().stem().string());
      for (const std::string& stem : stems) {
        if (static_cast<int>(names.size()) >= options.max_views_per_scene) break;
        names.push_back(stem);
        gt.push_back("");
        blurry.push_back("");
        blurry_names.push_back("");
      }
    }
    html += "<h3>" + HtmlEscape(scene_key) + "</h3>";
    if (names.empty()) {
      html += "<p>No test views.</p>";
      continue;
    }
    html += "<div class=\"grid-scroll\"><table class=\"views\" data-scene=\"" + HtmlEscape(scene_key) +
            "\"><thead><tr><th>view</th><th>ground truth</th><th>blurry input</th>";
    std::vector<std::string> shown;
    for (const std::string& m : methods)
      if (runs.count(m)) shown.push_back(m);
    for (const std::string& m : shown) html += "<th>" + HtmlEscape(m) + "</th>";
    html += "</tr></thead><tbody>";
    for (size_t v = 0; v < names.size(); ++v) {
      html += "<tr><th class=\"row\">" + HtmlEscape(names[v]) + "</th><td>" +
              FigureHtml(gt[v], gt[v].empty() ? "no ground truth" : "GT " + names[v], options, images) +
              "</td><td>" +
              FigureHtml(blurry[v],
                         blurry_names[v].empty() ? "no blurry view"
                                                 : "blurry training view " + blurry_names[v] + " (nearest)",
                         options, images) +
              "</td>";
      for (const std::string& m : shown) {
        const RunRecord& r = *runs.at(m);
        const fs::path run_dir = fs::path(r.path).parent_path();
        const std::string renders = r.results.value("renders_dir", "renders/test");
        const std::string path = FindImage(run_dir / renders, names[v]);
        std::string caption = m + " seed " + std::to_string(r.seed);
        if (r.results.contains("per_image") && r.results["per_image"].contains(names[v])) {
          const Json& pi = r.results["per_image"][names[v]];
          if (pi.contains("psnr") && pi["psnr"].is_number())
            caption += fmt::format(", {:.2f} dB", pi["psnr"].get<double>());
        }
        html += "<td>" + FigureHtml(path.empty() ? (run_dir / renders / (names[v] + ".png")).string() : path,
                                    caption, options, images) +
                "</td>";
      }
      html += "</tr>";
    }
    html += "</tbody></table></div>";
  }
  return html;
}

// The page's script: builds every chart from the inlined data. Errors (uncaught or through
// console.error) are written into #report-errors so that a test reading the DOM sees them.
constexpr const char* kErrorCaptureJs = R"JS(
window.__reportErrors = [];
(function () {
  function record(message) {
    window.__reportErrors.push(String(message));
    var el = document.getElementById('report-errors');
    if (el) { el.textContent = window.__reportErrors.join('\n'); el.hidden = false; }
    if (document.body) document.body.setAttribute('data-errors', String(window.__reportErrors.length));
  }
  window.addEventListener('error', function (e) { record('error: ' + e.message); });
  window.addEventListener('unhandledrejection', function (e) { record('rejection: ' + e.reason); });
  var original = console.error;
  console.error = function () {
    record('console.error: ' + Array.prototype.join.call(arguments, ' '));
    return original.apply(console, arguments);
  };
  window.__reportRecordError = record;
})();
)JS";

constexpr const char* kReportJs = R"JS(
(function () {
  var data = JSON.parse(document.getElementById('report-data').textContent);
  var palette = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2',
                 '#7f7f7f', '#bcbd22', '#17becf'];
  // Line styles of successive seeds.
  var dashes = [[], [6, 3], [2, 2], [8, 3, 2, 3], [12, 4]];
  var drawn = 0;
  Chart.defaults.animation = false;
  Chart.defaults.font.size = 11;
  function color(i) { return palette[i % palette.length]; }
  function box(parent, title) {
    var fig = document.createElement('div');
    fig.className = 'chart';
    var h = document.createElement('h4');
    h.textContent = title;
    fig.appendChild(h);
    var holder = document.createElement('div');
    holder.className = 'canvas-holder';
    var canvas = document.createElement('canvas');
    holder.appendChild(canvas);
    fig.appendChild(holder);
    parent.appendChild(fig);
    return canvas;
  }
  // Whiskers of +- std over seeds on the bars of dataset 0.
  var whiskers = {
    id: 'wsnerfWhiskers',
    afterDatasetsDraw: function (chart) {
      var ds = chart.data.datasets[0];
      if (!ds || !ds.wsnerfStd) return;
      var meta = chart.getDatasetMeta(0), y = chart.scales.y, ctx = chart.ctx;
      ctx.save();
      ctx.strokeStyle = '#222';
      ctx.lineWidth = 1.5;
      meta.data.forEach(function (bar, i) {
        var m = ds.data[i], s = ds.wsnerfStd[i];
        if (m === null || !s) return;
        var top = y.getPixelForValue(m + s), bottom = y.getPixelForValue(m - s);
        ctx.beginPath();
        ctx.moveTo(bar.x, top); ctx.lineTo(bar.x, bottom);
        ctx.moveTo(bar.x - 6, top); ctx.lineTo(bar.x + 6, top);
        ctx.moveTo(bar.x - 6, bottom); ctx.lineTo(bar.x + 6, bottom);
        ctx.stroke();
      });
      ctx.restore();
    }
  };
  function bars(parent, spec) {
    var points = [];
    spec.seeds.forEach(function (list, i) {
      list.forEach(function (p) { points.push({x: spec.methods[i], y: p.value, seed: p.seed}); });
    });
    var lo = Infinity, hi = -Infinity;
    spec.means.forEach(function (m, i) { lo = Math.min(lo, m - spec.stds[i]); hi = Math.max(hi, m + spec.stds[i]); });
    points.forEach(function (p) { lo = Math.min(lo, p.y); hi = Math.max(hi, p.y); });
    var pad = (hi - lo) * 0.15 || Math.abs(hi) * 0.05 || 1;
    new Chart(box(parent, spec.title), {
      type: 'bar',
      data: {
        labels: spec.methods,
        datasets: [
          {type: 'bar', label: 'mean over seeds (whisker: ± std)', data: spec.means, wsnerfStd: spec.stds,
           backgroundColor: spec.methods.map(function (_, i) { return color(i) + '99'; }),
           borderColor: spec.methods.map(function (_, i) { return color(i); }), borderWidth: 1},
          {type: 'scatter', label: 'each seed', data: points, backgroundColor: '#000', pointRadius: 3}
        ]
      },
      options: {
        responsive: true, maintainAspectRatio: false,
        scales: {x: {type: 'category'}, y: {min: lo - pad, max: hi + pad, title: {display: true, text: spec.metric}}},
        plugins: {legend: {position: 'bottom'}, tooltip: {callbacks: {label: function (c) {
          return c.datasetIndex === 1 ? 'seed ' + c.raw.seed + ': ' + c.raw.y.toFixed(4)
                                      : 'mean ' + c.raw.toFixed(4) + ' ± ' + spec.stds[c.dataIndex].toFixed(4);
        }}}}
      },
      plugins: [whiskers]
    });
    drawn++;
  }
  function lines(parent, spec) {
    var datasets = spec.series.map(function (s, i) {
      return {label: s.label, data: s.x.map(function (x, k) {
                var y = s.y[k];
                if (spec.log && y !== null && y <= 0) y = null;
                return {x: x, y: y};
              }),
              borderColor: color(s.color), backgroundColor: color(s.color), pointRadius: 0,
              borderWidth: 1.5, borderDash: dashes[s.dash % dashes.length], spanGaps: false};
    });
    new Chart(box(parent, spec.title), {
      type: 'line',
      data: {datasets: datasets},
      options: {
        responsive: true, maintainAspectRatio: false, parsing: true,
        scales: {x: {type: 'linear', title: {display: true, text: 'step'}},
                 y: {type: spec.log ? 'logarithmic' : 'linear', title: {display: true, text: spec.y_label || ''}}},
        plugins: {legend: {position: 'bottom'}}
      }
    });
    drawn++;
  }
  function section(id, specs, draw, empty) {
    var parent = document.getElementById(id);
    if (!parent) return;
    if (!specs.length) { var p = document.createElement('p'); p.textContent = empty; parent.appendChild(p); return; }
    specs.forEach(function (spec) {
      try { draw(parent, spec); } catch (e) { window.__reportRecordError('chart "' + spec.title + '": ' + e); }
    });
  }
  section('bars-charts', data.bars, bars, 'No metric values to plot.');
  section('curves-charts', data.curves, lines, 'No run has telemetry.');
  section('controller-charts', data.controller, lines, 'No run has controller telemetry (ctrl_* keys).');
  document.body.setAttribute('data-charts', String(drawn));
  document.body.setAttribute('data-errors', String(window.__reportErrors.length));
})();
)JS";

constexpr const char* kCss = R"CSS(
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0 auto; padding: 16px 24px; max-width: 1500px; color: #222; background: #fff; }
h1 { font-size: 22px; margin: 0 0 4px; } h2 { font-size: 18px; margin-top: 28px; border-bottom: 1px solid #ddd; padding-bottom: 4px; }
h3 { font-size: 15px; margin: 18px 0 6px; } h4 { font-size: 12px; margin: 0 0 4px; font-weight: 600; }
.meta { color: #555; font-size: 12px; } .note { color: #444; font-size: 12px; max-width: 1100px; }
nav a { margin-right: 12px; font-size: 13px; }
.side-by-side { display: flex; flex-wrap: wrap; gap: 24px; align-items: flex-start; }
table { border-collapse: collapse; font-size: 12px; }
caption { text-align: left; font-size: 12px; color: #555; padding-bottom: 4px; caption-side: top; }
th, td { border: 1px solid #ccc; padding: 3px 7px; } th { background: #f3f3f3; } th.group { text-align: center; }
th.row { text-align: left; white-space: nowrap; } td.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
td.missing, td.absent { color: #999; text-align: center; } .n { color: #777; font-size: 11px; }
td.ns { background: #fff7e0; } td.ref { background: #eef6ff; } .dagger { color: #b36b00; margin-left: 2px; }
table.paper { background: #fafafa; } table.paper th { background: #ececec; }
.charts { display: grid; grid-template-columns: repeat(auto-fill, minmax(340px, 1fr)); gap: 16px; }
.chart { border: 1px solid #e3e3e3; padding: 6px; } .canvas-holder { position: relative; height: 240px; }
.grid-scroll { overflow-x: auto; } table.views td { vertical-align: top; padding: 2px; }
figure { margin: 0; } figure img { display: block; width: 200px; height: auto; }
figcaption { font-size: 11px; color: #555; max-width: 200px; } .noimg { width: 160px; height: 60px; color: #999; font-size: 11px; display: flex; align-items: center; justify-content: center; border: 1px dashed #ccc; word-break: break-all; }
#report-errors { color: #b00; white-space: pre-wrap; }
)CSS";

std::string NowUtc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%d %H:%M UTC", &tm);
  return buffer;
}

}  // namespace

void HtmlReportOptions::Check() const {
  WSNERF_USER_CHECK(max_views_per_scene >= 0 && max_views_per_scene <= 1000,
                    "report: max_views_per_scene must be in [0, 1000], got ", max_views_per_scene);
  WSNERF_USER_CHECK(max_curve_points >= 2, "report: max_curve_points must be >= 2, got ", max_curve_points);
}

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Base64Encode(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) | (static_cast<uint8_t>(bytes[i + 1]) << 8) |
                       static_cast<uint8_t>(bytes[i + 2]);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = static_cast<uint8_t>(bytes[i]) << 16;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) | (static_cast<uint8_t>(bytes[i + 1]) << 8);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string JsonForScript(const Json& value) {
  const std::string text = value.dump(-1, ' ', false, Json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '<') out += "\\u003c";
    else out += c;
  }
  return out;
}

const std::string& ChartJsSource() {
  static const std::string kSource(kWsnerfChartJs, kWsnerfChartJsSize);
  return kSource;
}

const char* ChartJsVersion() { return "4.6.3"; }

std::string BuildHtmlReport(const std::vector<RunRecord>& records, const std::optional<Json>& paper,
                            const HtmlReportOptions& options, std::vector<std::string>* warnings,
                            const std::vector<FailedRun>& failures) {
  options.Check();
  std::vector<std::string> notes;
  for (const FailedRun& f : failures)
    notes.push_back(fmt::format("failed job {}/{} {} seed {} ({}): {}", f.dataset, f.scene, f.method,
                                f.seed, f.stage, f.error));
  const Table table1 = BuildTable(TableOneSpec(), records, failures);
  const Table table2 = BuildTable(TableTwoSpec(), records, failures);

  // Chart data.
  Json data = {{"bars", Json::array()}, {"curves", Json::array()}, {"controller", Json::array()}};
  for (const Json& c : BarCharts(table1, "Table I")) data["bars"].push_back(c);
  for (const Json& c : BarCharts(table2, "Table II")) data["bars"].push_back(c);

  // Telemetry, per scene (training curves) and per run (controller).
  std::map<std::string, std::vector<const RunRecord*>> scenes;
  for (const RunRecord& r : records) scenes[SceneKey(r)].push_back(&r);
  const std::vector<std::string> order = MethodOrder(records);
  auto rank = [&](const std::string& m) { return std::find(order.begin(), order.end(), m) - order.begin(); };
  for (auto& [scene_key, runs] : scenes) {
    std::sort(runs.begin(), runs.end(), [&](const RunRecord* a, const RunRecord* b) {
      return std::make_pair(rank(a->method), a->seed) < std::make_pair(rank(b->method), b->seed);
    });
    struct Curve {
      const char* key;
      const char* title;
      const char* y_label;
      bool log;
    };
    const std::vector<Curve> curves = {{"probe_psnr", "probe PSNR (test view during training)", "dB", false},
                                       {"loss", "training loss", "loss (log)", true}};
    std::map<std::string, Json> series;  // curve key -> series list
    // Controller charts of this scene: one per (method, panel), the method's seeds overlaid.
    struct ControllerChart {
      std::string method, title;
      Json series = Json::array();
    };
    std::vector<ControllerChart> controller;
    std::map<std::string, int> seed_ordinal;  // method -> seeds seen so far (the dash pattern)
    for (const RunRecord* r : runs) {
      const int color = static_cast<int>(rank(r->method));
      const int dash = seed_ordinal[r->method]++;
      const std::string path = (fs::path(r->path).parent_path() / "telemetry.jsonl").string();
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) {
        notes.push_back("no telemetry.jsonl for " + RunLabel(*r) + " on " + scene_key);
        continue;
      }
      const Telemetry t = ReadTelemetryFile(path);
      if (t.bad_lines > 0)
        notes.push_back(fmt::format("{}: {} malformed line(s) skipped", path, t.bad_lines));
      for (const Curve& c : curves) {
        auto it = t.series.find(c.key);
        if (it == t.series.end()) continue;
        if (!series.count(c.key)) series[c.key] = Json::array();
        series[c.key].push_back(SeriesJson(RunLabel(*r), it->second.first, it->second.second,
                                           options.max_curve_points, color, dash));
      }
      // Controller panels of this run.
      std::vector<std::string> ctrl_keys;
      for (const auto& [key, s] : t.series)
        if (key.rfind("ctrl_", 0) == 0) ctrl_keys.push_back(key);
      if (ctrl_keys.empty()) continue;
      std::sort(ctrl_keys.begin(), ctrl_keys.end(), NaturalLess);
      std::set<std::string> used;
      std::vector<std::pair<std::string, std::vector<std::string>>> panels;
      for (const ControllerPanel& p : ControllerPanels()) {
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
      for (const auto& panel : panels) {
        const std::string& title = panel.first;
        const std::vector<std::string>& keys = panel.second;
        auto chart = std::find_if(controller.begin(), controller.end(), [&](const ControllerChart& c) {
          return c.method == r->method && c.title == title;
        });
        if (chart == controller.end())
          chart = controller.insert(controller.end(), ControllerChart{r->method, title, Json::array()});
        for (size_t k = 0; k < keys.size(); ++k) {
          const auto& s = t.series.at(keys[k]);
          chart->series.push_back(SeriesJson(keys[k] + " s" + std::to_string(r->seed), s.first, s.second,
                                             options.max_curve_points, static_cast<int>(k), dash));
        }
      }
    }
    for (const ControllerChart& c : controller)
      data["controller"].push_back({{"title", c.method + " on " + scene_key + ": " + c.title},
                                    {"log", false},
                                    {"y_label", "value"},
                                    {"series", c.series}});
    for (const Curve& c : curves) {
      if (!series.count(c.key)) continue;
      data["curves"].push_back({{"title", scene_key + ": " + c.title},
                                {"log", c.log},
                                {"y_label", c.y_label},
                                {"series", series[c.key]}});
    }
  }

  int images = 0;
  const std::string grid = ViewGridHtml(records, options, &notes, &images);

  // Provenance.
  std::set<std::string> commits, presets, protocols;
  for (const RunRecord& r : records) {
    if (r.results.contains("environment") && r.results["environment"].is_object())
      commits.insert(r.results["environment"].value("git_commit", "unknown"));
    presets.insert(r.results.value("preset", "?"));
    protocols.insert(r.protocol.empty() ? "?" : r.protocol);
  }
  auto join = [](const std::set<std::string>& s) {
    std::string out;
    for (const std::string& v : s) out += (out.empty() ? "" : ", ") + v;
    return out.empty() ? std::string("-") : out;
  };

  std::string html;
  html.reserve(ChartJsSource().size() + (size_t{1} << 20));
  html += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
          "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
          "<meta name=\"generator\" content=\"wsnerf " + HtmlEscape(ProjectVersion()) + "\">"
          "<title>" + HtmlEscape(options.title) + "</title><style>" + kCss + "</style>"
          "<script>" + kErrorCaptureJs + "</script></head><body>\n";
  html += "<h1>" + HtmlEscape(options.title) + "</h1>";
  html += "<p class=\"meta\">" + std::to_string(records.size()) + " runs" +
          (options.runs_label.empty() ? "" : " from <code>" + HtmlEscape(options.runs_label) + "</code>") +
          " · generated " + NowUtc() + " by wsnerf " + HtmlEscape(ProjectVersion()) +
          " · runs' commits: " + HtmlEscape(join(commits)) + " · presets: " + HtmlEscape(join(presets)) +
          " · protocols: " + HtmlEscape(join(protocols)) + " · plots: Chart.js " + ChartJsVersion() +
          " (MIT)</p>";
  html += "<pre id=\"report-errors\" hidden></pre>";
  html += "<nav><a href=\"#sec-table-1\">Table I</a><a href=\"#sec-table-2\">Table II</a>"
          "<a href=\"#sec-per-run\">Per run</a><a href=\"#sec-bars\">Metric bars</a>"
          "<a href=\"#sec-curves\">Training curves</a><a href=\"#sec-controller\">Controller</a>"
          "<a href=\"#sec-views\">Test views</a><a href=\"#sec-notes\">Notes</a></nav>\n";
  int index = 1;
  for (const Table* table : {&table1, &table2}) {
    const std::string id = "table-" + std::to_string(index++);
    html += "<section id=\"sec-" + id + "\"><h2>" + HtmlEscape(table->spec.title) + "</h2>";
    html += "<div class=\"side-by-side\">" + OursTableHtml(*table, id);
    if (paper && paper->contains(table->spec.paper_key) && (*paper)[table->spec.paper_key].is_object())
      html += PaperTableHtml(*table, *paper, id + "-paper");
    else
      html += "<p class=\"note\">The paper's numbers are not available (no paper tables file).</p>";
    html += "</div>";
    std::set<int> seeds;
    for (const auto& row : table->cells)
      for (const Cell& cell : row)
        if (cell.seeds > 0) seeds.insert(cell.seeds);
    std::string seed_text;
    for (int s : seeds) seed_text += (seed_text.empty() ? "" : ", ") + std::to_string(s);
    html += "<p class=\"note\">Seeds per cell: " + (seed_text.empty() ? "-" : seed_text) +
            ". '-' = no run, 'absent' = the metric's weights were not available. Each cell averages "
            "the scenes of a seed, then the seeds (sample std).";
    if (const std::string note = SignificanceNote(*table); !note.empty())
      html += " " + HtmlEscape(note + " Hover a cell for its p-value.");
    html += "</p></section>\n";
  }
  html += "<section id=\"sec-per-run\"><h2>Per scene and seed</h2>" + PerRunTableHtml(records) + "</section>\n";
  html += "<section id=\"sec-bars\"><h2>Metric bars (mean over seeds, whisker ± std, dots = seeds)</h2>"
          "<div id=\"bars-charts\" class=\"charts\"></div></section>\n";
  html += "<section id=\"sec-curves\"><h2>Training curves (colour = method, line style = seed)</h2><div id=\"curves-charts\" class=\"charts\"></div></section>\n";
  html += "<section id=\"sec-controller\"><h2>Controller telemetry (per method; line style = seed)</h2><div id=\"controller-charts\" class=\"charts\"></div></section>\n";
  html += "<section id=\"sec-views\"><h2>Test views</h2><p class=\"note\">Per scene: the sharp ground "
          "truth of each test view, the blurry training view nearest to it in capture order (test views "
          "have no blurry capture of their own), and each method's render (its lowest seed).</p>" +
          grid + "</section>\n";
  html += "<section id=\"sec-notes\"><h2>Notes</h2>";
  if (notes.empty()) {
    html += "<p class=\"note\">None.</p>";
  } else {
    html += "<ul class=\"note\">";
    for (const std::string& n : notes) html += "<li>" + HtmlEscape(n) + "</li>";
    html += "</ul>";
  }
  html += fmt::format("<p class=\"meta\">{} image(s) inlined. Chart.js {} © Chart.js Contributors, "
                      "MIT License (reports/vendor/chartjs/LICENSE.md).</p></section>\n",
                      images, ChartJsVersion());
  html += "<script type=\"application/json\" id=\"report-data\">" + JsonForScript(data) + "</script>\n";
  html += "<script>/*! Chart.js " + std::string(ChartJsVersion()) + " | MIT License */\n" + ChartJsSource() + "\n</script>\n";
  html += std::string("<script>") + kReportJs + "</script>\n</body></html>\n";
  if (warnings) *warnings = notes;
  return html;
}

HtmlReportResult WriteHtmlReport(const std::string& runs_dir, const std::string& out_dir,
                                 const std::optional<Json>& paper, HtmlReportOptions options) {
  if (options.runs_label.empty()) options.runs_label = fs::absolute(runs_dir).lexically_normal().string();
  const std::vector<RunRecord> records = CollectResults(runs_dir);
  HtmlReportResult result;
  const std::string html =
      BuildHtmlReport(records, paper, options, &result.warnings, CollectFailures(runs_dir));
  CreateDirectories(out_dir);
  result.path = (fs::path(out_dir) / "report.html").string();
  WriteFileAtomic(result.path, html);
  result.runs = records.size();
  result.bytes = html.size();
  return result;
}

}  // namespace wsnerf
