// End to end: `wsnerf report` on a synthetic folder of runs (reports/html_report_fake_runs.h),
// then the page opened in headless Chromium: it renders (a screenshot that is not blank), its
// scripts raise no error (none on Chromium's console log, none captured into the DOM), every
// chart is drawn and the tables are in the DOM. Skipped with a message where Chromium is missing.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/testing.h"
#include "reports/html_report_fake_runs.h"

namespace wsnerf {
namespace {

// $WSNERF_CHROMIUM, else the first of chromium / chromium-browser / google-chrome on PATH.
std::string FindChromium() {
  if (const char* env = std::getenv("WSNERF_CHROMIUM")) return env;
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    const testing::CommandResult r = testing::RunCommand(std::string("command -v ") + name);
    if (r.exit_code == 0 && !r.output.empty()) return r.output.substr(0, r.output.find('\n'));
  }
  return "";
}

// Lines of Chromium's log that carry the page's console output or a script error.
std::string ConsoleLines(const std::string& log) {
  std::istringstream in(log);
  std::string line, out;
  while (std::getline(in, line))
    if (line.find(":CONSOLE") != std::string::npos || line.find("Uncaught") != std::string::npos)
      out += line + "\n";
  return out;
}

TEST(HtmlReportE2eTest, ReportRendersInHeadlessChromiumWithoutErrors) {
  const std::string chromium = FindChromium();
  if (chromium.empty())
    GTEST_SKIP() << "headless Chromium not found (Debian: apt-get install chromium, as "
                    "ci/install_deps.sh does; or set WSNERF_CHROMIUM): the browser check of the "
                    "HTML report is skipped";
  const std::string dir = testing::MakeTempDir("html_report_e2e");
  const std::string runs = testing::WriteFakeRuns(dir);
  const testing::CommandResult report = testing::RunCommand(
      std::string(WSNERF_EXE) + " report " + runs + " --out " + dir + "/out --title 'Fake <runs>'");
  ASSERT_EQ(report.exit_code, 0) << report.output;
  const std::string page = dir + "/out/report.html";
  ASSERT_TRUE(std::filesystem::exists(page)) << report.output;
  EXPECT_NE(report.output.find("18 runs"), std::string::npos) << report.output;

  // Root needs --no-sandbox; a private profile keeps runs independent. The virtual time budget
  // lets the page's scripts and layout settle before the capture.
  const std::string browser = "'" + chromium + "' --headless --no-sandbox --disable-gpu "
                              "--disable-dev-shm-usage --no-first-run --hide-scrollbars "
                              "--user-data-dir=" + dir + "/profile --enable-logging=stderr --v=0 "
                              "--virtual-time-budget=10000 --window-size=1400,2600 ";
  const std::string url = "file://" + page;
  const std::string png = dir + "/screenshot.png";
  const testing::CommandResult shot = testing::RunCommand(browser + "--screenshot=" + png + " " + url);
  ASSERT_EQ(shot.exit_code, 0) << shot.output;
  EXPECT_EQ(ConsoleLines(shot.output), "") << "console output while rendering the report";
  const cv::Mat image = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << "no screenshot at " << png << "\n" << shot.output;
  EXPECT_EQ(image.cols, 1400);
  cv::Scalar mean, stddev;
  cv::meanStdDev(image, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 10.0) << "the screenshot is (nearly) uniform";
  // Coloured pixels: the charts' bars and lines and the inlined images (text alone is grey).
  int coloured = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      coloured += std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60;
    }
  EXPECT_GT(coloured, 5000) << "no charts or images visible in " << png;

  const std::string dom_path = dir + "/dom.html";
  const testing::CommandResult dump = testing::RunCommand(
      "(" + browser + "--dump-dom " + url + " > " + dom_path + " 2> " + dir + "/dom.log)");
  ASSERT_EQ(dump.exit_code, 0) << ReadFileToString(dir + "/dom.log");
  EXPECT_EQ(ConsoleLines(ReadFileToString(dir + "/dom.log")), "");
  const std::string dom = ReadFileToString(dom_path);
  for (const char* id : {"id=\"table-1\"", "id=\"table-1-paper\"", "id=\"table-2\"",
                         "id=\"table-2-paper\"", "id=\"per-run\""})
    EXPECT_NE(dom.find(id), std::string::npos) << id << " not in the DOM";
  EXPECT_NE(dom.find("<title>Fake &lt;runs&gt;</title>"), std::string::npos);
  EXPECT_NE(dom.find("data-errors=\"0\""), std::string::npos)
      << "errors captured by the page:\n" << dom.substr(dom.find("report-errors"), 2000);
  // Every chart was built: 5 bar charts, 4 training curves, 4 controller panels x 3 (scene,
  // method) pairs with controller telemetry.
  std::smatch charts;
  ASSERT_TRUE(std::regex_search(dom, charts, std::regex("data-charts=\"([0-9]+)\"")));
  EXPECT_EQ(charts[1], "21");
  size_t canvases = 0;
  for (size_t at = dom.find("<canvas"); at != std::string::npos; at = dom.find("<canvas", at + 1)) ++canvases;
  EXPECT_EQ(canvases, 21u);
  // Keep the screenshot for a look when asked to.
  if (const char* keep = std::getenv("WSNERF_KEEP_REPORT_SCREENSHOT")) {
    std::filesystem::copy_file(png, keep, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::copy_file(page, std::string(keep) + ".html", std::filesystem::copy_options::overwrite_existing);
  } else {
    std::filesystem::remove_all(dir);
  }
}

}  // namespace
}  // namespace wsnerf
