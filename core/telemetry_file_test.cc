#include "core/telemetry_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

class TelemetryFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("telemetry_file");
    path_ = dir_ + "/telemetry.jsonl";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void Write(const std::string& text) {
    std::ofstream out(path_);
    out << text;
  }
  std::string ErrorOf(const TelemetryReadOptions& options) {
    try {
      ReadTelemetryFile(path_, options);
    } catch (const FileError& e) {
      return e.what();
    }
    return "(no error)";
  }
  std::string dir_, path_;
};

TEST_F(TelemetryFileTest, ReadsRecordsAndSkipsBlankLines) {
  Write("{\"step\": 0, \"loss\": 0.5}\n \t\r\n\n{\"step\": 10, \"event\": \"refresh\"}\n");
  const TelemetryFile file = ReadTelemetryFile(path_);
  ASSERT_EQ(file.records.size(), 2u);
  EXPECT_EQ(file.records[1]["event"], "refresh");
  EXPECT_EQ(file.bad_lines, 0);
}

TEST_F(TelemetryFileTest, StrictModeNamesTheFileTheLineAndTheReason) {
  const std::string good = "{\"step\": 0, \"loss\": 1}\n\n";  // lines 1 and 2
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"step\": 5, \"loss\": ", "line 3 is not valid JSON"},  // a torn line
      {"[1, 2]", "line 3 is not a JSON object"},
      {"{\"loss\": 1}", "line 3 has no numeric \"step\""},
      {"{\"step\": \"5\"}", "line 3 has no numeric \"step\""}};
  for (const auto& [line, reason] : cases) {
    Write(good + line + "\n");
    const std::string message = ErrorOf({});
    EXPECT_NE(message.find(path_), std::string::npos) << message;
    EXPECT_NE(message.find(reason), std::string::npos) << message;
  }
}

TEST_F(TelemetryFileTest, SteplessRecordsPassWhenNotRequired) {
  Write("{\"loss\": 1}\n");
  TelemetryReadOptions options;
  options.require_step = false;
  EXPECT_EQ(ReadTelemetryFile(path_, options).records.size(), 1u);
  Write("[1]\n");
  EXPECT_NE(ErrorOf(options).find("line 1 is not a JSON object"), std::string::npos);
}

TEST_F(TelemetryFileTest, LenientModeCountsBadLines) {
  Write("{\"step\": 0, \"loss\": 1}\n[1]\n{\"loss\": 2}\n{\"step\": 1, \"loss\": 3}\n{\"step\": 2");
  TelemetryReadOptions options;
  options.bad_lines = BadTelemetryLines::kSkip;
  const TelemetryFile file = ReadTelemetryFile(path_, options);
  EXPECT_EQ(file.records.size(), 2u);
  EXPECT_EQ(file.bad_lines, 3);
}

TEST_F(TelemetryFileTest, AMissingFileIsAnErrorInEitherMode) {
  path_ = dir_ + "/absent.jsonl";
  TelemetryReadOptions lenient;
  lenient.bad_lines = BadTelemetryLines::kSkip;
  EXPECT_NE(ErrorOf({}).find("cannot open"), std::string::npos);
  EXPECT_NE(ErrorOf(lenient).find("cannot open"), std::string::npos);
}

TEST(TelemetrySeriesTest, NumbersBooleansAndNullsAreValuesTextIsLeftOut) {
  const std::vector<Json> records = {
      Json{{"step", 0}, {"loss", 0.5}},
      Json{{"step", 10}, {"event", "refresh"}, {"loss", nullptr}, {"flag", true}},
      Json{{"loss", 7.0}},  // no step: not a point
      Json{{"step", 20}, {"loss", 0.25}, {"list", {1, 2}}}};
  const std::map<std::string, TelemetrySeries> series = TelemetrySeriesOf(records);
  EXPECT_EQ(series.count("event"), 0u);
  EXPECT_EQ(series.count("list"), 0u);
  const TelemetrySeries& loss = series.at("loss");
  EXPECT_EQ(loss.steps, (std::vector<double>{0, 10, 20}));
  ASSERT_EQ(loss.values.size(), 3u);
  EXPECT_EQ(loss.values[0], 0.5);
  EXPECT_TRUE(std::isnan(loss.values[1]));
  EXPECT_EQ(loss.values[2], 0.25);
  EXPECT_EQ(series.at("flag").values, (std::vector<double>{1.0}));
}

}  // namespace
}  // namespace wsnerf
