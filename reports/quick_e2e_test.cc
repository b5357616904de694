// End to end: `wsnerf quick --preset tiny` with a one-scene matrix generates data, trains the
// three native methods, writes results and tables; running it again redoes nothing.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

int RunWsnerf(const std::string& args, std::string* output) {
  const testing::CommandResult r = testing::RunCommand(std::string(WSNERF_EXE) + " " + args);
  *output += r.output;
  return r.exit_code;
}

TEST(QuickE2eTest, TinyQuickJobProducesTablesAndResumesWithoutRedoingWork) {
  const std::string dir = testing::MakeTempDir("quick_e2e");
  WriteJsonFile(dir + "/matrix.json", Json::parse(R"({
      "name": "tiny", "preset": "tiny",
      "datasets": [{"name": "motion", "root": "data/motion/test", "scenes": ["scene000"]}],
      "methods": ["nerf", "bad-nerf", "sharp-oracle"], "seeds": [0],
      "overrides": ["iterations=60", "checkpoint_every=30"]})"));
  std::string output;
  ASSERT_EQ(RunWsnerf("quick --preset tiny --out " + dir + " --matrix " + dir + "/matrix.json", &output),
            0)
      << output;
  EXPECT_NE(output.find("3 to run"), std::string::npos) << output;
  for (const char* method : {"nerf", "bad-nerf", "sharp-oracle"}) {
    const std::string results = dir + "/runs/tiny/motion/scene000/" + method + "/seed0/results.json";
    ASSERT_TRUE(std::filesystem::exists(results)) << results;
    const Json j = ReadJsonFile(results);
    EXPECT_EQ(j["method"], method);
    EXPECT_TRUE(j["mean"]["psnr"].is_number()) << j["mean"];
    EXPECT_TRUE(j["mean"]["ssim_deblurnerf"].is_number());
    EXPECT_EQ(j["mean"]["lpips_alex"], "absent");  // no weights given
  }
  const std::string table = ReadFileToString(dir + "/tables/table1.md");
  for (const char* row : {"| nerf |", "| bad-nerf |", "| sharp-oracle |"})
    EXPECT_NE(table.find(row), std::string::npos) << table;
  EXPECT_TRUE(std::filesystem::exists(dir + "/data/preview.png"));
  const std::string report = ReadFileToString(dir + "/tables/report.html");  // throws if absent
  EXPECT_NE(report.find("sharp-oracle"), std::string::npos);

  std::string again;
  ASSERT_EQ(RunWsnerf("quick --preset tiny --out " + dir + " --matrix " + dir + "/matrix.json", &again),
            0)
      << again;
  EXPECT_NE(again.find("kept"), std::string::npos) << again;
  EXPECT_NE(again.find("3 done, 0 to run"), std::string::npos) << again;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
