#include "reports/html_report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/testing.h"
#include "reports/html_report_fake_runs.h"
#include "reports/tables.h"

namespace wsnerf {
namespace {

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The JSON inlined in <script id="report-data">.
Json InlinedData(const std::string& html) {
  const std::string open = "<script type=\"application/json\" id=\"report-data\">";
  const size_t begin = html.find(open);
  EXPECT_NE(begin, std::string::npos);
  const size_t end = html.find("</script>", begin);
  return Json::parse(html.substr(begin + open.size(), end - begin - open.size()));
}

// The cells of our table `id`: row name -> the markup of each <td>, in column order.
std::map<std::string, std::vector<std::string>> OursCells(const std::string& html,
                                                          const std::string& id) {
  const size_t begin = html.find("<table id=\"" + id + "\"");
  EXPECT_NE(begin, std::string::npos) << id;
  const std::string table = html.substr(begin, html.find("</table>", begin) - begin);
  std::map<std::string, std::vector<std::string>> rows;
  const std::string row_open = "<tr><th class=\"row\">";
  for (size_t at = table.find(row_open); at != std::string::npos;
       at = table.find(row_open, at + 1)) {
    const size_t name_end = table.find("</th>", at);
    const size_t row_end = table.find("</tr>", name_end);
    std::vector<std::string>& cells =
        rows[table.substr(at + row_open.size(), name_end - at - row_open.size())];
    for (size_t td = table.find("<td", name_end); td < row_end; td = table.find("<td", td + 1))
      cells.push_back(table.substr(td, table.find("</td>", td) - td));
  }
  return rows;
}

TEST(HtmlReportTest, EscapesMarkupCharacters) {
  EXPECT_EQ(HtmlEscape("<a href=\"x\">Tom & Jerry's</a>"),
            "&lt;a href=&quot;x&quot;&gt;Tom &amp; Jerry&#39;s&lt;/a&gt;");
  EXPECT_EQ(HtmlEscape("plain ± 1.0"), "plain ± 1.0");
}

TEST(HtmlReportTest, Base64MatchesRfc4648Vectors) {
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64Encode(std::string("\xff\x00\x80", 3)), "/wCA");
}

TEST(HtmlReportTest, JsonInScriptCannotCloseTheElement) {
  const std::string text = JsonForScript(Json{{"m", "</script><script>alert(1)</script>"}});
  EXPECT_EQ(text.find('<'), std::string::npos) << text;
  EXPECT_EQ(Json::parse(text)["m"], "</script><script>alert(1)</script>");
  // Invalid UTF-8 is replaced rather than thrown.
  EXPECT_NO_THROW(JsonForScript(Json{{"m", std::string("\xff\xfe")}}));
}

TEST(HtmlReportTest, ChartJsIsEmbeddedWhole) {
  const std::string& js = ChartJsSource();
  EXPECT_GT(js.size(), 100000u);
  EXPECT_NE(js.find("Chart.js v" + std::string(ChartJsVersion())), std::string::npos);
  EXPECT_EQ(js.find("</script"), std::string::npos);
  // The embedded bytes are the vendored file's.
  EXPECT_EQ(js, ReadFileToString(std::string(WSNERF_SOURCE_DIR) +
                                 "/reports/vendor/chartjs/chart.umd.min.js"));
}

class HtmlReportRunsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("html_report");
    runs_ = testing::WriteFakeRuns(dir_);
    records_ = CollectResults(runs_);
    paper_ = ReadPaperTables(std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string dir_, runs_;
  std::vector<RunRecord> records_;
  std::optional<Json> paper_;
};

TEST_F(HtmlReportRunsTest, EveryTableIsPresentWithOursAndThePaperApart) {
  ASSERT_EQ(records_.size(), 18u);
  ASSERT_TRUE(paper_.has_value());
  std::vector<std::string> warnings;
  const std::string html = BuildHtmlReport(records_, paper_, {}, &warnings);
  for (const char* id : {"id=\"table-1\"", "id=\"table-1-paper\"", "id=\"table-2\"",
                         "id=\"table-2-paper\"", "id=\"per-run\""})
    EXPECT_EQ(Count(html, id), 1u) << id;
  // Ours: mean ± std with the seed count; the paper's values only in the paper's tables.
  const size_t ours = html.find("id=\"table-1\"");
  const size_t paper = html.find("id=\"table-1-paper\"");
  const std::string ours_table = html.substr(ours, html.find("</table>", ours) - ours);
  const std::string paper_table = html.substr(paper, html.find("</table>", paper) - paper);
  EXPECT_NE(ours_table.find("(n=3)"), std::string::npos) << ours_table;
  EXPECT_NE(ours_table.find("23.30"), std::string::npos) << ours_table;  // ws-nerf motion PSNR
  EXPECT_EQ(ours_table.find("30.04"), std::string::npos);               // the paper's WS-NeRF
  EXPECT_NE(paper_table.find("30.04"), std::string::npos) << paper_table;
  EXPECT_NE(paper_table.find("WS-NeRF <span class=\"n\">(ws-nerf)</span>"), std::string::npos);
  // The paper's row order, not the JSON's sorted keys.
  EXPECT_LT(paper_table.find("Deblur-NeRF"), paper_table.find("BAD-NeRF"));
  EXPECT_LT(paper_table.find("DeepDeblurRF"), paper_table.find("WS-NeRF"));
  EXPECT_EQ(paper_table.find("23.30"), std::string::npos);
  // Table II holds the ablation row; Table I does not.
  const size_t t2 = html.find("id=\"table-2\"");
  EXPECT_NE(html.substr(t2, html.find("</table>", t2) - t2).find("ws-nerf/no-mamba"), std::string::npos);
  EXPECT_EQ(ours_table.find("ws-nerf/no-mamba"), std::string::npos);
  // The best cell is bold; the per-run table keeps every seed (3 seeds x 6 method-datasets).
  EXPECT_NE(ours_table.find("<strong>23.30"), std::string::npos);
  const size_t per_run = html.find("id=\"per-run\"");
  EXPECT_EQ(Count(html.substr(per_run, html.find("</table>", per_run) - per_run), "<tr><td>"), 18u);
  // The real scene has no scene_dir: named in the notes.
  bool named = false;
  for (const std::string& w : warnings) named |= w.find("real/scene000") != std::string::npos;
  EXPECT_TRUE(named);
}

TEST_F(HtmlReportRunsTest, SignificanceMarkFollowsThePairedTest) {
  const Table table = BuildTable(TableOneSpec(), records_);
  const std::string html = BuildHtmlReport(records_, paper_, {}, nullptr);
  bool any_ns = false;
  for (const auto& row : table.cells)
    for (const Cell& cell : row) any_ns |= cell.NotSignificant();
  // With 3 pairs no difference reaches 5%: the dagger shows.
  EXPECT_TRUE(any_ns);
  EXPECT_NE(html.find("<span class=\"dagger\">†</span>"), std::string::npos);
  EXPECT_NE(html.find("paired sign-flip permutation"), std::string::npos);
}

// Six pairs per cell, some differences significant at 5% and some not
// (testing::SignificanceRecords): the dagger, and the "ns" shading, are on exactly the cells whose
// paired test cannot tell them from their column's best.
TEST(HtmlReportSignificanceTest, DaggerMarksExactlyTheCellsThePairedTestCannotSeparate) {
  const std::string dir = testing::MakeTempDir("html_report_significance");
  const std::vector<RunRecord> records = testing::SignificanceRecords(dir);
  const std::set<std::pair<std::string, std::string>> daggers = {
      {"gamma", "motion:psnr"}, {"beta", "motion:ssim_deblurnerf"}};
  const Table table = BuildTable(TableOneSpec(), records);
  ASSERT_EQ(table.rows, (std::vector<std::string>{"alpha", "beta", "gamma"}));
  std::vector<std::string> columns;
  for (const ColumnGroup& g : table.spec.groups)
    for (const std::string& m : g.metrics) columns.push_back(g.name + ":" + m);
  // The fixture's p-values: two tested cells per motion column, the rest of the table empty.
  int tested = 0;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    for (size_t c = 0; c < columns.size(); ++c) {
      const Cell& cell = table.cells[r][c];
      if (!cell.p_value) continue;
      ++tested;
      EXPECT_EQ(cell.pairs, 6);
      EXPECT_EQ(cell.NotSignificant(), daggers.count({table.rows[r], columns[c]}) == 1)
          << table.rows[r] << " " << columns[c] << ": p = " << *cell.p_value;
    }
  }
  EXPECT_EQ(tested, 6);

  const std::string html = BuildHtmlReport(records, std::nullopt, {}, nullptr);
  const auto cells = OursCells(html, "table-1");
  ASSERT_EQ(cells.size(), 3u);
  for (const auto& [row, tds] : cells) {
    ASSERT_EQ(tds.size(), columns.size()) << row;
    for (size_t c = 0; c < columns.size(); ++c) {
      const bool expected = daggers.count({row, columns[c]}) == 1;
      const std::string open_tag = tds[c].substr(0, tds[c].find('>'));
      EXPECT_EQ(tds[c].find("<span class=\"dagger\">†</span>") != std::string::npos, expected)
          << row << " " << columns[c] << ": " << tds[c];
      EXPECT_EQ(open_tag.find(" ns") != std::string::npos, expected) << row << " " << columns[c];
    }
  }
  // Nowhere else (Table II has none of these methods).
  EXPECT_EQ(Count(html, "<span class=\"dagger\">†</span>"), 2u);
  std::filesystem::remove_all(dir);
}

// A method whose runs used random-init DINOv2 (as every ws-nerf run without its weights does):
// every one of its cells carries the mark and the note names it; the other rows carry none.
TEST(HtmlReportNotRealTest, CellsOfRunsWithRandomWeightsAreMarkedAndExplained) {
  const std::string dir = testing::MakeTempDir("html_report_not_real");
  std::vector<RunRecord> records = testing::SignificanceRecords(dir);
  for (RunRecord& r : records) {
    if (r.method != "beta") continue;
    r.results["weights"] = {{"dinov2", {{"random-init", true}, {"seed", 0}}}};
  }
  const std::string html = BuildHtmlReport(records, std::nullopt, {}, nullptr);
  const std::string mark = "<span class=\"not-real\">‡</span>";
  for (const auto& [row, tds] : OursCells(html, "table-1")) {
    for (const std::string& td : tds) {
      if (td.find("class=\"missing") != std::string::npos) continue;  // no run: nothing to mark
      EXPECT_EQ(td.find(mark) != std::string::npos, row == "beta") << row << ": " << td;
    }
  }
  EXPECT_NE(html.find("computed with weights that were not real"), std::string::npos);
  EXPECT_NE(html.find("beta: DINOv2 random-init"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_F(HtmlReportRunsTest, DataImagesAndScriptsAreInlined) {
  const std::string html = BuildHtmlReport(records_, paper_, {}, nullptr);
  // Nothing is fetched: no external script, stylesheet or image.
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_FALSE(std::regex_search(html, std::regex("src=\"(https?:|file:|/)")));
  EXPECT_NE(html.find(ChartJsSource()), std::string::npos);
  // Grid of the motion scene: 2 test views x (GT + blurry + 4 methods) images; the real scene
  // (no scene folder) 2 views x its 2 methods' renders.
  EXPECT_EQ(Count(html, "src=\"data:image/png;base64,"), 2u * 6 + 2u * 2);
  EXPECT_NE(html.find("blurry training view 001 (nearest)"), std::string::npos);
  EXPECT_NE(html.find("blurry training view 007 (nearest)"), std::string::npos);
  // The GT of view 008 is nv/008.png, byte for byte.
  const std::string gt = Base64Encode(ReadFileToString(dir_ + "/data/motion/test/scene000/nv/008.png"));
  EXPECT_NE(html.find("base64," + gt + "\""), std::string::npos);

  const Json data = InlinedData(html);
  // Bars: Table I motion PSNR and SSIM, real NIQE; Table II motion PSNR and SSIM.
  ASSERT_EQ(data["bars"].size(), 5u) << data["bars"].dump();
  const Json& psnr = data["bars"][0];
  EXPECT_EQ(psnr["metric"], "psnr");
  EXPECT_EQ(psnr["methods"], Json({"bad-nerf", "nerf", "ws-nerf"}));  // first appearance
  EXPECT_NEAR(psnr["means"][2].get<double>(), 23.3, 1e-9);
  EXPECT_NEAR(psnr["stds"][2].get<double>(), 0.3, 1e-9);
  ASSERT_EQ(psnr["seeds"][2].size(), 3u);
  EXPECT_NEAR(psnr["seeds"][2][1]["value"].get<double>(), 23.3, 1e-9);
  // Curves: probe PSNR and loss for both scenes, every run a series.
  ASSERT_EQ(data["curves"].size(), 4u);
  EXPECT_EQ(data["curves"][0]["series"].size(), 12u);
  EXPECT_EQ(data["curves"][0]["series"][0]["x"].size(), 21u);
  // Controller: 4 panels (confidence+damping, routing, reward, other) per (scene, method) with
  // ctrl_* keys (motion: ws-nerf and ws-nerf/no-mamba; real: ws-nerf), the 3 seeds overlaid.
  ASSERT_EQ(data["controller"].size(), 4u * 3);
  EXPECT_EQ(data["controller"][1]["series"].size(), 3u * 3);  // routing: 3 keys x 3 seeds
  EXPECT_EQ(data["controller"][1]["series"][3]["label"], "ctrl_route_0 s1");
  EXPECT_EQ(data["controller"][1]["series"][3]["dash"], 1);
  bool saw_null = false;
  for (const Json& chart : data["controller"])
    for (const Json& s : chart["series"])
      for (const Json& y : s["y"]) saw_null |= y.is_null();
  EXPECT_TRUE(saw_null);  // the NaN reward stays a gap
}

TEST_F(HtmlReportRunsTest, UntrustedNamesAreEscaped) {
  std::vector<RunRecord> records = records_;
  records[0].method = "<img src=x onerror=alert(1)>";
  records[0].results["method"] = records[0].method;
  const std::string html = BuildHtmlReport(records, paper_, {}, nullptr);
  EXPECT_EQ(html.find("<img src=x"), std::string::npos);
  EXPECT_NE(html.find("&lt;img src=x onerror=alert(1)&gt;"), std::string::npos);
  // In the chart data (where no raw '<' is, see above) the name survives as a JSON string.
  EXPECT_NE(InlinedData(html).dump().find("<img src=x onerror=alert(1)>"), std::string::npos);
}

TEST_F(HtmlReportRunsTest, LongCurvesAreThinnedKeepingTheLastPoint) {
  HtmlReportOptions options;
  options.max_curve_points = 5;
  const Json data = InlinedData(BuildHtmlReport(records_, paper_, options, nullptr));
  const Json& x = data["curves"][0]["series"][0]["x"];
  EXPECT_LE(x.size(), 6u);
  EXPECT_EQ(x.back(), 200);
  EXPECT_EQ(x.front(), 0);
}

TEST_F(HtmlReportRunsTest, WritesReportHtmlAndSurvivesAMissingTelemetryAndRender) {
  std::filesystem::remove(runs_ + "/motion/scene000/nerf/seed0/telemetry.jsonl");
  std::filesystem::remove(runs_ + "/motion/scene000/nerf/seed0/renders/test/008.png");
  // A run still writing its last telemetry line.
  std::string partial = ReadFileToString(runs_ + "/motion/scene000/bad-nerf/seed0/telemetry.jsonl");
  WriteFileAtomic(runs_ + "/motion/scene000/bad-nerf/seed0/telemetry.jsonl", partial + "{\"step\": 21");
  const HtmlReportResult result = WriteHtmlReport(runs_, dir_ + "/out", std::nullopt, {});
  EXPECT_EQ(result.path, dir_ + "/out/report.html");
  EXPECT_EQ(result.runs, 18u);
  const std::string html = ReadFileToString(result.path);
  EXPECT_EQ(html.size(), result.bytes);
  EXPECT_NE(html.find("missing: "), std::string::npos);
  EXPECT_NE(html.find("no telemetry.jsonl for nerf s0"), std::string::npos);
  EXPECT_NE(html.find("1 malformed line(s) skipped"), std::string::npos);
  EXPECT_NE(html.find("The paper's numbers are not available"), std::string::npos);
  EXPECT_EQ(html.find("id=\"table-1-paper\""), std::string::npos);
}

}  // namespace
}  // namespace wsnerf
