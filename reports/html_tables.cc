#include "reports/html_tables.h"

#include <algorithm>
#include <set>
#include <tuple>

#include <fmt/format.h>

#include "metrics/metric_registry.h"
#include "reports/html_escape.h"

namespace wsnerf::html {
namespace {

constexpr const char* kDagger = "†";

std::string TableHeader(const TableSpec& spec, const std::string& first) {
  std::string html = "<thead><tr><th rowspan=\"2\">" + HtmlEscape(first) + "</th>";
  for (const ColumnGroup& g : spec.groups)
    html += fmt::format("<th colspan=\"{}\" class=\"group\">{}</th>", g.metrics.size(),
                        HtmlEscape(GroupTitle(g.name)));
  html += "</tr><tr>";
  for (const ColumnGroup& g : spec.groups)
    for (const std::string& m : g.metrics)
      html +=
          "<th title=\"" + HtmlEscape(m) + "\">" + HtmlEscape(ShortName(m) + Arrow(m)) + "</th>";
  return html + "</tr></thead>";
}

std::string CellHtml(const Cell& cell, const std::string& metric, bool best) {
  if (cell.absent)
    return "<td class=\"absent\" title=\"the metric's weights were not available\">absent</td>";
  if (cell.Empty() && cell.failed > 0)
    return "<td class=\"missing failed\" title=\"the job(s) failed: see the notes\">failed</td>";
  if (cell.Empty()) return "<td class=\"missing\" title=\"no run\">-</td>";
  const int d = Decimals(metric);
  std::string text = fmt::format("{:.{}f}", cell.mean, d);
  if (cell.seeds >= 2)
    text += fmt::format(" ± {:.{}f} <span class=\"n\">(n={})</span>", cell.std, d, cell.seeds);
  if (cell.NotSignificant()) text += "<span class=\"dagger\">" + std::string(kDagger) + "</span>";
  if (!cell.not_real.empty())
    text += "<span class=\"not-real\">" + std::string(kNotRealMark) + "</span>";
  std::string title = fmt::format("{} seed(s), {} scene(s) per seed", cell.seeds, cell.scenes);
  for (const std::string& what : cell.not_real) title += "; " + what;
  if (cell.reference) title += "; reference of the paired test";
  if (cell.p_value)
    title += fmt::format("; paired test vs reference: p = {:.3g} over {} pair(s)", *cell.p_value,
                         cell.pairs);
  std::string cls;
  if (best) cls += " best";
  if (cell.NotSignificant()) cls += " ns";
  if (cell.reference) cls += " ref";
  if (!cell.not_real.empty()) cls += " not-real";
  if (best) text = "<strong>" + text + "</strong>";
  return "<td class=\"num" + cls + "\" title=\"" + HtmlEscape(title) + "\">" + text + "</td>";
}

std::string OursTableHtml(const Table& table, const std::string& id) {
  const std::vector<FlatColumn> flat = FlatColumns(table.spec);
  const std::vector<int> best = BestRows(table);
  std::string html = "<table id=\"" + id +
                     "\" class=\"results\"><caption>Ours: mean ± std over "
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
  std::string html = "<table id=\"" + id +
                     "\" class=\"paper\"><caption>The paper, as printed "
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
          html += "<td class=\"num\">" +
                  fmt::format("{:.{}f}", values[k].get<double>(), Decimals(g.metrics[k])) + "</td>";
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

// Which seed counts the cells have, what '-' and 'absent' mean, and the dagger's test.
std::string SeedNoteHtml(const Table& table) {
  std::set<int> seeds;
  for (const auto& row : table.cells)
    for (const Cell& cell : row)
      if (cell.seeds > 0) seeds.insert(cell.seeds);
  std::string seed_text;
  for (int s : seeds) seed_text += (seed_text.empty() ? "" : ", ") + std::to_string(s);
  std::string html =
      "<p class=\"note\">Seeds per cell: " + (seed_text.empty() ? "-" : seed_text) +
      ". '-' = no run, 'absent' = the metric's weights were not available. Each cell averages "
      "the scenes of a seed, then the seeds (sample std).";
  if (const std::string note = SignificanceNote(table); !note.empty())
    html += " " + HtmlEscape(note + " Hover a cell for its p-value.");
  if (const std::string note = NotRealNote(table); !note.empty()) html += " " + HtmlEscape(note);
  if (const std::string note = ScoringNote(table); !note.empty()) html += " " + HtmlEscape(note);
  return html + "</p>";
}

}  // namespace

std::string Arrow(const std::string& metric) { return HigherIsBetter(metric) ? "↑" : "↓"; }

std::vector<FlatColumn> FlatColumns(const TableSpec& spec) {
  std::vector<FlatColumn> flat;
  for (const ColumnGroup& g : spec.groups)
    for (const std::string& m : g.metrics) flat.push_back({g.name, m});
  return flat;
}

std::string TableSectionHtml(const Table& table, const std::optional<Json>& paper,
                             const std::string& id) {
  std::string html = "<section id=\"sec-" + id + "\"><h2>" + HtmlEscape(table.spec.title) + "</h2>";
  html += "<div class=\"side-by-side\">" + OursTableHtml(table, id);
  if (paper && paper->contains(table.spec.paper_key) && (*paper)[table.spec.paper_key].is_object())
    html += PaperTableHtml(table, *paper, id + "-paper");
  else
    html += "<p class=\"note\">The paper's numbers are not available (no paper tables file).</p>";
  html += "</div>";
  return html + SeedNoteHtml(table) + "</section>\n";
}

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
  std::string html =
      "<table id=\"per-run\" class=\"results\"><thead><tr><th>dataset</th><th>scene"
      "</th><th>method</th><th>seed</th>";
  for (const std::string& m : metrics) html += "<th>" + HtmlEscape(m) + "</th>";
  html += "<th>train s</th><th>rays/s</th><th>peak MB</th></tr></thead><tbody>";
  for (const RunRecord* r : sorted) {
    html += "<tr><td>" + HtmlEscape(r->dataset) + "</td><td>" + HtmlEscape(r->scene) + "</td><td>" +
            HtmlEscape(r->method) + "</td><td class=\"num\">" + std::to_string(r->seed) + "</td>";
    for (const std::string& m : metrics)
      html += "<td class=\"num\">" +
              HtmlEscape(FormatNumber(r->mean.contains(m) ? r->mean[m] : Json(), m)) + "</td>";
    const Json timings = r->results.contains("timings") && r->results["timings"].is_object()
                             ? r->results["timings"]
                             : Json::object();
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

}  // namespace wsnerf::html
