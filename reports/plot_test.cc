#include "reports/plot.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "core/error.h"
#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// A controller-like run: every standard panel has data; `phase` shifts the curves.
std::string SyntheticTelemetry(double phase) {
  std::string text;
  for (int step = 0; step <= 1000; step += 50) {
    const double t = step / 1000.0;
    Json r = {{"step", step},
              {"loss", 0.1 * std::exp(-3 * t) + 1e-3},
              {"loss_recon", 0.05 * std::exp(-2 * t) + 1e-3},
              {"lr_grid", 0.01},
              {"ctrl_confidence", 0.5 + 0.4 * std::sin(6 * t + phase)},
              {"ctrl_damp", step > 600 ? 1.0 : 0.0},
              {"ctrl_route_1", 0.2 + 0.1 * std::cos(5 * t + phase)},
              {"ctrl_route_2", 0.3},
              {"ctrl_route_3", 0.5 - 0.1 * std::cos(5 * t + phase)},
              {"ctrl_reward", 0.1 * std::sin(9 * t + phase)},
              {"ctrl_mask_mean", 0.4}};
    if (step % 250 == 0) r["probe_psnr"] = 20 + 5 * t + phase;
    text += r.dump() + "\n";
  }
  return text;
}

std::string MakeRun(const std::string& name, double phase) {
  const std::string dir = testing::MakeTempDir(name);
  WriteText(dir + "/telemetry.jsonl", SyntheticTelemetry(phase));
  WriteText(dir + "/config.json",
            R"({"method": "ws-nerf", "dataset": "motion", "scene": "cozy", "seed": 3})");
  return dir;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PlotTest, ReadsNumbersNullsAndBooleansAndSkipsText) {
  const std::string dir = testing::MakeTempDir("plot_read");
  const std::string path = dir + "/telemetry.jsonl";
  WriteText(path,
            "{\"step\": 0, \"loss\": 0.5, \"probe_psnr\": 20.0}\n"
            "\n"
            "{\"step\": 10, \"event\": \"refresh\", \"loss\": null, \"flag\": true}\n"
            "{\"step\": 20, \"loss\": 0.25}\n");
  const auto series = ReadTelemetrySeries(path);
  ASSERT_EQ(series.count("event"), 0u);  // text is not plottable
  ASSERT_EQ(series.count("step"), 0u);
  const PlotSeries& loss = series.at("loss");
  EXPECT_EQ(loss.key, "loss");
  EXPECT_EQ(loss.steps, (std::vector<double>{0, 10, 20}));
  ASSERT_EQ(loss.values.size(), 3u);
  EXPECT_EQ(loss.values[0], 0.5);
  EXPECT_TRUE(std::isnan(loss.values[1]));  // null breaks the line
  EXPECT_EQ(loss.values[2], 0.25);
  EXPECT_EQ(series.at("probe_psnr").steps, (std::vector<double>{0}));
  EXPECT_EQ(series.at("flag").values, (std::vector<double>{1.0}));
}

TEST(PlotTest, MalformedLinesNameTheFileAndLine) {
  const std::string dir = testing::MakeTempDir("plot_malformed");
  const std::string path = dir + "/telemetry.jsonl";
  const std::string good = "{\"step\": 0, \"loss\": 1}\n\n";  // lines 1 and 2
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"step\": 5, \"loss\": ", "not valid JSON"},  // a torn line
      {"[1, 2]", "not a JSON object"},
      {"{\"loss\": 1}", "no numeric \"step\""},
      {"{\"step\": \"5\"}", "no numeric \"step\""}};
  for (const auto& [line, reason] : cases) {
    WriteText(path, good + line + "\n");
    const std::string message = ErrorOf([&] { ReadTelemetrySeries(path); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("line 3 "), std::string::npos) << message;
    EXPECT_NE(message.find(reason), std::string::npos) << message;
  }
  EXPECT_NE(ErrorOf([&] { ReadTelemetrySeries(dir + "/absent.jsonl"); }).find("cannot open"),
            std::string::npos);
}

TEST(PlotTest, StandardPanelsSkipAbsentKeysAndOrderRoutesByNumber) {
  std::map<std::string, PlotSeries> series;
  for (const char* key : {"ctrl_route_10", "ctrl_route_2", "ctrl_route_1", "loss", "loss_guide",
                          "probe_psnr", "lr_grid"}) {
    series[key] = PlotSeries{key, {0, 1}, {0.5, 0.25}};
  }
  const std::vector<PlotPanel> panels = TelemetryPanels(series, {}, nullptr);
  ASSERT_EQ(panels.size(), 3u);  // no confidence, reward or mask keys: those panels are omitted
  EXPECT_EQ(panels[0].title, "routing weights");
  ASSERT_EQ(panels[0].series.size(), 3u);
  EXPECT_EQ(panels[0].series[0].key, "ctrl_route_1");
  EXPECT_EQ(panels[0].series[1].key, "ctrl_route_2");
  EXPECT_EQ(panels[0].series[2].key, "ctrl_route_10");
  EXPECT_EQ(panels[1].title, "loss terms");
  EXPECT_TRUE(panels[1].log_y);
  ASSERT_EQ(panels[1].series.size(), 2u);
  EXPECT_EQ(panels[1].series[0].key, "loss_guide");  // the panel's order, not the file's
  EXPECT_EQ(panels[1].series[1].key, "loss");
  EXPECT_EQ(panels[2].title, "probe PSNR");
  EXPECT_FALSE(panels[2].log_y);
}

TEST(PlotTest, KeysGiveOnePanelEachAndReportTheMissingOnes) {
  std::map<std::string, PlotSeries> series;
  for (const char* key : {"loss", "lr_grid"}) series[key] = PlotSeries{key, {0}, {1}};
  std::vector<std::string> missing;
  const std::vector<PlotPanel> panels =
      TelemetryPanels(series, {"lr_grid", "no_such_key", "loss"}, &missing);
  ASSERT_EQ(panels.size(), 2u);
  EXPECT_EQ(panels[0].title, "lr_grid");
  EXPECT_FALSE(panels[0].log_y);
  EXPECT_EQ(panels[1].title, "loss");
  EXPECT_TRUE(panels[1].log_y);  // a loss key keeps its log axis
  EXPECT_EQ(panels[1].y_label, "loss (log scale)");
  EXPECT_EQ(panels[0].y_label, "value");
  EXPECT_EQ(missing, (std::vector<std::string>{"no_such_key"}));
}

TEST(PlotTest, ImageSizeFollowsPanelCountAndColumns) {
  PlotOptions options;  // 1600 wide, rows of 420, title 60, 2 columns
  EXPECT_EQ(PlotImageSize(1, options), std::make_pair(1600, 60 + 420));
  EXPECT_EQ(PlotImageSize(3, options), std::make_pair(1600, 60 + 2 * 420));
  EXPECT_EQ(PlotImageSize(6, options), std::make_pair(1600, 60 + 3 * 420));
  options.columns = 3;
  EXPECT_EQ(PlotImageSize(6, options), std::make_pair(1600, 60 + 2 * 420));
  options.width = 100;
  EXPECT_THROW(options.Check(), UserError);
  options = PlotOptions();
  options.columns = 5;  // 320 pixels a panel leave no room for the data next to the legend
  EXPECT_THROW(options.Check(), UserError);
}

TEST(PlotTest, TitleComesFromConfigJson) {
  const std::string dir = testing::MakeTempDir("plot_title");
  EXPECT_EQ(RunPlotTitle(dir), "telemetry: " + fs::path(dir).filename().string());
  WriteText(dir + "/config.json",
            R"({"method": "bad-nerf", "dataset": "defocus", "scene": "tanabata", "seed": 2})");
  EXPECT_EQ(RunPlotTitle(dir), "telemetry: bad-nerf on defocus/tanabata, seed 2");
  WriteText(dir + "/config.json", "{\"method\": ");
  EXPECT_THROW(RunPlotTitle(dir), FileError);
}

// The figure is a real picture: the expected size, not blank, and it changes with the data.
TEST(PlotTest, WritesANonBlankPngOfTheExpectedSizeThatFollowsTheData) {
  const std::string a = MakeRun("plot_png_a", 0.0);
  const std::string b = MakeRun("plot_png_b", 1.5);
  const RunPlotResult result = PlotRunTelemetry(a, "", {}, PlotOptions());
  EXPECT_EQ(result.path, a + "/telemetry.png");
  // Each of the six standard groups has at least one key in the synthetic file.
  EXPECT_EQ(result.panels.size(), 6u);
  EXPECT_TRUE(result.missing.empty());
  PlotRunTelemetry(b, "", {}, PlotOptions());

  const cv::Mat image_a = cv::imread(a + "/telemetry.png", cv::IMREAD_COLOR);
  const cv::Mat image_b = cv::imread(b + "/telemetry.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(image_a.empty());
  ASSERT_FALSE(image_b.empty());
  const auto [width, height] = PlotImageSize(6, PlotOptions());
  EXPECT_EQ(image_a.cols, width);
  EXPECT_EQ(image_a.rows, height);  // 60 + 3 * 420 = 1320

  cv::Mat gray;
  cv::cvtColor(image_a, gray, cv::COLOR_BGR2GRAY);
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  // Measured: mean 248.3, std 33.1 (white page, black axes and text, coloured curves). A blank
  // page has std 0; 20 is ~60% of the measured std.
  EXPECT_GT(stddev[0], 20.0);
  EXPECT_GT(mean[0], 200.0);  // the background is white, not black
  // Coloured curves, not only black text: pixels whose channels differ by > 60.
  cv::Mat channels[3];
  cv::split(image_a, channels);
  cv::Mat red_blue;
  cv::absdiff(channels[2], channels[0], red_blue);
  const cv::Mat chroma = red_blue > 60;
  // Measured: 0.88% of the pixels; the bound (0.2%) is under a quarter of it.
  EXPECT_GT(cv::countNonZero(chroma), image_a.total() / 500);

  cv::Mat diff;
  cv::absdiff(image_a, image_b, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  // Measured: 2.2% of the pixels change when the curves are phase-shifted (title, axes and
  // legends do not); the bound (0.5%) is a quarter of it. The same data renders byte-identical.
  EXPECT_GT(cv::countNonZero(diff > 0), image_a.total() / 200);

  // Atomic write: nothing but the PNG was added to the run directory.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(a)) {
    ++files;
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
  EXPECT_EQ(files, 3);  // telemetry.jsonl, config.json, telemetry.png
}

TEST(PlotTest, KeysOptionAndOutPathMakeAOnePanelFigure) {
  const std::string dir = MakeRun("plot_keys", 0.0);
  const std::string out = dir + "/sub/lr.png";
  const RunPlotResult result = PlotRunTelemetry(dir, out, {"lr_grid", "absent_key"}, PlotOptions());
  EXPECT_EQ(result.path, out);
  EXPECT_EQ(result.panels, (std::vector<std::string>{"lr_grid"}));
  EXPECT_EQ(result.missing, (std::vector<std::string>{"absent_key"}));
  const cv::Mat image = cv::imread(out, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 1600);
  EXPECT_EQ(image.rows, 60 + 420);
  EXPECT_FALSE(fs::exists(dir + "/telemetry.png"));
}

TEST(PlotTest, RunErrorsNameWhatIsWrong) {
  const std::string dir = testing::MakeTempDir("plot_errors");
  EXPECT_NE(ErrorOf([&] { PlotRunTelemetry(dir, "", {}, PlotOptions()); }).find("no telemetry"),
            std::string::npos);
  WriteText(dir + "/telemetry.jsonl", "{\"step\": 0, \"lr_grid\": 0.01, \"rays_per_s\": 5}\n");
  const std::string none = ErrorOf([&] { PlotRunTelemetry(dir, "", {}, PlotOptions()); });
  EXPECT_NE(none.find("none of the standard panels' keys"), std::string::npos) << none;
  EXPECT_NE(none.find("lr_grid, rays_per_s"), std::string::npos) << none;
  EXPECT_NE(ErrorOf([&] { PlotRunTelemetry(dir, dir + "/x.jpg", {"lr_grid"}, PlotOptions()); })
                .find("must end in .png"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir + "/telemetry.png"));
}

// Degenerate data still gives a figure: a lone point, a constant, only NaN, and non-positive
// values on the log axis.
TEST(PlotTest, DegenerateSeriesStillDraw) {
  const std::string dir = testing::MakeTempDir("plot_degenerate");
  const double nan = std::nan("");
  std::vector<PlotPanel> panels = {
      {"lone point", "value", false, {{"a", {5}, {1.0}}}},
      {"constant", "value", false, {{"b", {0, 1, 2}, {3.0, 3.0, 3.0}}}},
      {"nan only", "value", false, {{"c", {0, 1}, {nan, nan}}}},
      {"log of non-positive", "value", true, {{"d", {0, 1}, {0.0, -1.0}}}},
  };
  const std::string path = dir + "/degenerate.png";
  WritePlotPng(panels, "degenerate # data", path, PlotOptions());
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.rows, 60 + 2 * 420);
}

}  // namespace
}  // namespace wsnerf
