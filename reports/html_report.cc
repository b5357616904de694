#include "reports/html_report.h"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <set>

#include <fmt/format.h>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "reports/html_charts.h"
#include "reports/html_images.h"
#include "reports/html_tables.h"
#include "reports/tables.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

std::string NowUtc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%d %H:%M UTC", &tm);
  return buffer;
}

std::vector<std::string> FailureNotes(const std::vector<FailedRun>& failures) {
  std::vector<std::string> notes;
  for (const FailedRun& f : failures)
    notes.push_back(fmt::format("failed job {}/{} {} seed {} ({}): {}", f.dataset, f.scene,
                                f.method, f.seed, f.stage, f.error));
  return notes;
}

std::string HeadHtml(const HtmlReportOptions& options) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
         "<meta name=\"generator\" content=\"wsnerf " +
         HtmlEscape(ProjectVersion()) + "\"><title>" + HtmlEscape(options.title) +
         "</title><style>" + ReportCss() + "</style><script>" + ErrorCaptureScript() +
         "</script></head><body>\n";
}

// The line under the title: where the runs came from, when and by what the page was made, and
// the runs' commits, presets and protocols.
std::string ProvenanceHtml(const std::vector<RunRecord>& records,
                           const HtmlReportOptions& options) {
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
  return "<p class=\"meta\">" + std::to_string(records.size()) + " runs" +
         (options.runs_label.empty()
              ? ""
              : " from <code>" + HtmlEscape(options.runs_label) + "</code>") +
         " · generated " + NowUtc() + " by wsnerf " + HtmlEscape(ProjectVersion()) +
         " · runs' commits: " + HtmlEscape(join(commits)) +
         " · presets: " + HtmlEscape(join(presets)) +
         " · protocols: " + HtmlEscape(join(protocols)) + " · plots: Chart.js " + ChartJsVersion() +
         " (MIT)</p>";
}

constexpr const char* kNavHtml =
    "<nav><a href=\"#sec-table-1\">Table I</a><a href=\"#sec-table-2\">Table II</a>"
    "<a href=\"#sec-per-run\">Per run</a><a href=\"#sec-bars\">Metric bars</a>"
    "<a href=\"#sec-curves\">Training curves</a><a href=\"#sec-controller\">Controller</a>"
    "<a href=\"#sec-views\">Test views</a><a href=\"#sec-notes\">Notes</a></nav>\n";

// The sections whose charts the page's script draws from the inlined data.
constexpr const char* kChartSectionsHtml =
    "<section id=\"sec-bars\"><h2>Metric bars (mean over seeds, whisker ± std, dots = seeds)</h2>"
    "<div id=\"bars-charts\" class=\"charts\"></div></section>\n"
    "<section id=\"sec-curves\"><h2>Training curves (colour = method, line style = seed)</h2>"
    "<div id=\"curves-charts\" class=\"charts\"></div></section>\n"
    "<section id=\"sec-controller\"><h2>Controller telemetry (per method; line style = seed)"
    "</h2><div id=\"controller-charts\" class=\"charts\"></div></section>\n";

std::string ViewsSectionHtml(const std::string& grid) {
  return "<section id=\"sec-views\"><h2>Test views</h2><p class=\"note\">Per scene: the sharp "
         "ground truth of each test view, the blurry training view nearest to it in capture order "
         "(test views have no blurry capture of their own), and each method's render (its lowest "
         "seed).</p>" +
         grid + "</section>\n";
}

std::string NotesSectionHtml(const std::vector<std::string>& notes, int images) {
  std::string html = "<section id=\"sec-notes\"><h2>Notes</h2>";
  if (notes.empty()) {
    html += "<p class=\"note\">None.</p>";
  } else {
    html += "<ul class=\"note\">";
    for (const std::string& n : notes) html += "<li>" + HtmlEscape(n) + "</li>";
    html += "</ul>";
  }
  return html + fmt::format(
                    "<p class=\"meta\">{} image(s) inlined. Chart.js {} © Chart.js Contributors, "
                    "MIT License (reports/vendor/chartjs/LICENSE.md).</p></section>\n",
                    images, ChartJsVersion());
}

// The chart data, Chart.js, then the script that draws the one with the other.
std::string ScriptsHtml(const Json& data) {
  return "<script type=\"application/json\" id=\"report-data\">" + JsonForScript(data) +
         "</script>\n" + "<script>/*! Chart.js " + std::string(ChartJsVersion()) +
         " | MIT License */\n" + ChartJsSource() + "\n</script>\n" + "<script>" + ReportScript() +
         "</script>\n</body></html>\n";
}

}  // namespace

void HtmlReportOptions::Check() const {
  WSNERF_USER_CHECK(max_views_per_scene >= 0 && max_views_per_scene <= 1000,
                    "report: max_views_per_scene must be in [0, 1000], got ", max_views_per_scene);
  WSNERF_USER_CHECK(max_curve_points >= 2, "report: max_curve_points must be >= 2, got ",
                    max_curve_points);
}

std::string BuildHtmlReport(const std::vector<RunRecord>& records, const std::optional<Json>& paper,
                            const HtmlReportOptions& options, std::vector<std::string>* warnings,
                            const std::vector<FailedRun>& failures) {
  options.Check();
  std::vector<std::string> notes = FailureNotes(failures);
  const Table table1 = BuildTable(TableOneSpec(), records, failures);
  const Table table2 = BuildTable(TableTwoSpec(), records, failures);
  // Notes in page order: failures, telemetry, then views.
  const Json data = html::ChartData(table1, table2, records, options.max_curve_points, &notes);
  int images = 0;
  const std::string grid = html::ViewGridHtml(records, options, &notes, &images);

  std::string page;
  page.reserve(ChartJsSource().size() + (size_t{1} << 20));
  page += HeadHtml(options);
  page += "<h1>" + HtmlEscape(options.title) + "</h1>";
  page += ProvenanceHtml(records, options);
  page += "<pre id=\"report-errors\" hidden></pre>";
  page += kNavHtml;
  page += html::TableSectionHtml(table1, paper, "table-1");
  page += html::TableSectionHtml(table2, paper, "table-2");
  page += "<section id=\"sec-per-run\"><h2>Per scene and seed</h2>" +
          html::PerRunTableHtml(records) + "</section>\n";
  page += kChartSectionsHtml;
  page += ViewsSectionHtml(grid);
  page += NotesSectionHtml(notes, images);
  page += ScriptsHtml(data);
  if (warnings) *warnings = notes;
  return page;
}

HtmlReportResult WriteHtmlReport(const std::string& runs_dir, const std::string& out_dir,
                                 const std::optional<Json>& paper, HtmlReportOptions options) {
  if (options.runs_label.empty())
    options.runs_label = fs::absolute(runs_dir).lexically_normal().string();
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
