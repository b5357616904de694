#include "reports/regress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

RunRecord Record(const std::string& method, const std::string& scene, uint64_t seed, double psnr,
                 double lpips, const std::string& dataset = "motion") {
  Json results = {{"method", method}, {"dataset", dataset}, {"scene", scene}, {"seed", seed},
                  {"protocol", "blurrf"},
                  {"mean", {{"psnr", psnr}, {"lpips_alex", lpips}, {"ssim_deblurnerf", "absent"}}}};
  return ParseRunRecord(results, "mem/results.json");
}

// Two methods, two scenes, two seeds.
std::vector<RunRecord> Store(double nerf_psnr_shift = 0, double oracle_lpips_shift = 0) {
  std::vector<RunRecord> r;
  for (uint64_t seed : {0, 1}) {
    r.push_back(Record("nerf", "a", seed, 20 + seed + nerf_psnr_shift, 0.30));
    r.push_back(Record("nerf", "b", seed, 22 + seed + nerf_psnr_shift, 0.32));
    r.push_back(Record("sharp-oracle", "a", seed, 25 + seed, 0.10 + oracle_lpips_shift));
    r.push_back(Record("sharp-oracle", "b", seed, 27 + seed, 0.12 + oracle_lpips_shift));
  }
  return r;
}

Baseline BaselineOf(const std::vector<RunRecord>& records, const std::string& tol = "psnr=0.2,lpips=0.01") {
  Baseline b;
  b.source = {{"results", "mem"}, {"command", "wsnerf bench m.json"}};
  b.tolerances = ParseTolerances(tol);
  b.cells = BuildCells(records);
  return b;
}

const CellComparison& Find(const RegressReport& report, const std::string& method,
                           const std::string& scene, const std::string& metric) {
  for (const CellComparison& c : report.cells)
    if (c.method == method && c.scene == scene && c.metric == metric) return c;
  static CellComparison none;
  ADD_FAILURE() << "no cell " << method << " " << scene << " " << metric;
  return none;
}

TEST(RegressTest, CellsAreTableAndSceneMeansPerSeedAndAbsentMetricsMakeNone) {
  const std::vector<BaselineCell> cells = BuildCells(Store());
  // 2 methods x 2 metrics x (1 table cell + 2 scenes); ssim was absent.
  ASSERT_EQ(cells.size(), 12u);
  for (const BaselineCell& c : cells) EXPECT_NE(c.metric, "ssim_deblurnerf");
  const BaselineCell& table = cells[0];  // nerf | motion | lpips_alex (sorted by key)
  EXPECT_EQ(table.method, "nerf");
  EXPECT_EQ(table.metric, "lpips_alex");
  EXPECT_EQ(table.scene, "");
  EXPECT_FALSE(table.higher_is_better);
  EXPECT_EQ(table.scenes, 2);
  EXPECT_NEAR(table.values.at(0), 0.31, 1e-12);
  bool found = false;
  for (const BaselineCell& c : cells) {
    if (c.method == "nerf" && c.metric == "psnr" && c.scene.empty()) {
      found = true;
      EXPECT_DOUBLE_EQ(c.values.at(0), 21.0);  // mean of scenes a, b at seed 0
      EXPECT_DOUBLE_EQ(c.values.at(1), 22.0);
      EXPECT_DOUBLE_EQ(c.Mean(), 21.5);
      EXPECT_TRUE(c.higher_is_better);
    }
  }
  EXPECT_TRUE(found);
}

TEST(RegressTest, BaselineRoundTripsThroughItsFile) {
  const std::string dir = testing::MakeTempDir("regress_file");
  Baseline b = BaselineOf(Store(), "psnr=0.2,scene.psnr=0.5,ssim_deblurnerf=0.01");
  b.requirements = {"sharp-oracle>nerf:psnr@motion+1"};
  WriteBaseline(dir + "/b.json", b);
  const Json j = ReadJsonFile(dir + "/b.json");
  EXPECT_EQ(j["format"], "wsnerf-regress-baseline");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["cells"][0]["better"], "lower");
  EXPECT_EQ(j["cells"][0]["seeds"], Json::array({0, 1}));
  const Baseline back = ReadBaseline(dir + "/b.json");
  EXPECT_EQ(BaselineToJson(back), BaselineToJson(b));

  // Malformed files name the file and the field.
  Json bad = j;
  bad["version"] = 7;
  WriteJsonFile(dir + "/v.json", bad);
  try {
    ReadBaseline(dir + "/v.json");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/v.json");
    EXPECT_NE(std::string(e.what()).find("version"), std::string::npos) << e.what();
  }
  bad = j;
  bad["cells"][1]["values"] = {{"zero", 1.0}};
  WriteJsonFile(dir + "/s.json", bad);
  try {
    ReadBaseline(dir + "/s.json");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("cells[1].values"), std::string::npos) << e.what();
  }
  bad = j;
  bad["tolerances"]["psnrr"] = 1;
  WriteJsonFile(dir + "/t.json", bad);
  EXPECT_THROW(ReadBaseline(dir + "/t.json"), FileError);
  EXPECT_THROW(ReadBaseline(dir + "/none.json"), FileError);
  std::filesystem::remove_all(dir);
}

TEST(RegressTest, TolerancesParseAndTheMostSpecificKeyWins) {
  const Tolerances t = ParseTolerances("psnr=0.2,ssim=0.01,scene.psnr=0.5,lpips_alex=0.003");
  EXPECT_DOUBLE_EQ(ToleranceFor(t, "psnr", false), 0.2);
  EXPECT_DOUBLE_EQ(ToleranceFor(t, "psnr", true), 0.5);
  EXPECT_DOUBLE_EQ(ToleranceFor(t, "psnr_chmean", true), 0.5);  // family of scene cells
  EXPECT_DOUBLE_EQ(ToleranceFor(t, "ssim_deblurnerf", true), 0.01);
  EXPECT_DOUBLE_EQ(ToleranceFor(t, "lpips_alex", false), 0.003);
  EXPECT_DOUBLE_EQ(ToleranceFor(t, "niqe", false), 0.0);  // none given: exact
  auto error = [](const std::string& text) {
    try {
      ParseTolerances(text);
    } catch (const UserError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("psnr=0.2,sims=0.1").find("'sims'"), std::string::npos);
  EXPECT_NE(error("psnr").find("not key=value"), std::string::npos);
  EXPECT_NE(error("psnr=abc").find("psnr"), std::string::npos);
  EXPECT_NE(error("psnr=-1").find(">= 0"), std::string::npos);
  EXPECT_NE(error("psnr=0.1,,ssim=1").find("empty entry"), std::string::npos);
  EXPECT_EQ(ParseTolerances("").size(), 0u);
}

TEST(RegressTest, RequirementsParse) {
  const Requirement r = ParseRequirement("sharp-oracle>nerf:psnr@motion+0.5");
  EXPECT_EQ(r.better, "sharp-oracle");
  EXPECT_EQ(r.worse, "nerf");
  EXPECT_EQ(r.metric, "psnr");
  EXPECT_EQ(r.dataset, "motion");
  EXPECT_DOUBLE_EQ(r.margin, 0.5);
  const Requirement ablation = ParseRequirement("ws-nerf>ws-nerf/no-mamba:lpips_alex");
  EXPECT_EQ(ablation.worse, "ws-nerf/no-mamba");
  EXPECT_EQ(ablation.dataset, "");
  for (const char* bad : {"nerf:psnr", "a>b", "a>a:psnr", "a>b:bogus", "a>b:psnr@", "a>b:psnr+x"})
    EXPECT_THROW(ParseRequirement(bad), UserError) << bad;
}

TEST(RegressTest, SameResultsPassAndShiftsBeyondToleranceFailInTheMetricsDirection) {
  const Baseline base = BaselineOf(Store());
  RegressReport same = Regress(base, Store(), {});
  EXPECT_TRUE(same.Passed()) << same.Text();
  EXPECT_NE(same.Text().find("12 cells compared, 12 unchanged"), std::string::npos) << same.Text();

  // Within tolerance: passes, and the moved cells are listed.
  RegressReport small = Regress(base, Store(-0.15), {});
  EXPECT_TRUE(small.Passed()) << small.Text();
  EXPECT_EQ(Find(small, "nerf", "", "psnr").verdict, Verdict::kOk);
  EXPECT_NE(small.Text().find("-0.15"), std::string::npos) << small.Text();

  // PSNR lower by 0.3 dB: worse (higher is better).
  RegressReport psnr = Regress(base, Store(-0.3), {});
  EXPECT_FALSE(psnr.Passed());
  EXPECT_EQ(psnr.failures, 3);  // the table cell and both scenes
  const CellComparison& c = Find(psnr, "nerf", "", "psnr");
  EXPECT_EQ(c.verdict, Verdict::kWorse);
  EXPECT_NEAR(*c.now - *c.baseline, -0.3, 1e-9);
  EXPECT_DOUBLE_EQ(c.tolerance, 0.2);
  EXPECT_EQ(c.seeds, (std::vector<uint64_t>{0, 1}));
  // PSNR higher: reported as better, passes.
  RegressReport up = Regress(base, Store(+0.3), {});
  EXPECT_TRUE(up.Passed());
  EXPECT_EQ(Find(up, "nerf", "a", "psnr").verdict, Verdict::kBetter);
  // LPIPS higher by 0.02: worse (lower is better).
  RegressReport lpips = Regress(base, Store(0, 0.02), {});
  EXPECT_FALSE(lpips.Passed());
  EXPECT_EQ(Find(lpips, "sharp-oracle", "b", "lpips_alex").verdict, Verdict::kWorse);
  // --tol overrides the baseline's tolerance.
  RegressOptions loose;
  loose.tolerances = ParseTolerances("psnr=0.5");
  EXPECT_TRUE(Regress(base, Store(-0.3), loose).Passed());
  // A per-scene tolerance leaves the table cell's.
  RegressOptions scenes;
  scenes.tolerances = ParseTolerances("scene.psnr=0.5");
  const RegressReport only_table = Regress(base, Store(-0.3), scenes);
  EXPECT_EQ(only_table.failures, 1);
  EXPECT_EQ(Find(only_table, "nerf", "", "psnr").verdict, Verdict::kWorse);
}

TEST(RegressTest, MissingCellsFailUnlessAllowedAndNewCellsAreReported) {
  const Baseline base = BaselineOf(Store());
  std::vector<RunRecord> fewer = Store();
  fewer.erase(std::remove_if(fewer.begin(), fewer.end(),
                             [](const RunRecord& r) { return r.scene == "b" && r.seed == 1; }),
              fewer.end());
  RegressReport r = Regress(base, fewer, {});
  EXPECT_FALSE(r.Passed());
  // Scene b lost seed 1: its cells are missing; the table cells lost a scene at seed 1 and moved.
  EXPECT_EQ(Find(r, "nerf", "b", "psnr").verdict, Verdict::kMissing);
  EXPECT_NE(r.Text().find("missing"), std::string::npos);
  RegressOptions allow;
  allow.allow_missing = true;
  EXPECT_EQ(Find(Regress(base, fewer, allow), "nerf", "b", "psnr").failed, false);

  // Extra seeds and methods: compared on the baseline's seeds; the new method is "new".
  std::vector<RunRecord> more = Store();
  more.push_back(Record("nerf", "a", 7, 5.0, 0.9));  // a bad extra seed is not compared
  more.push_back(Record("bad-nerf", "a", 0, 23, 0.2));
  RegressReport extra = Regress(base, more, {});
  EXPECT_EQ(Find(extra, "bad-nerf", "a", "psnr").verdict, Verdict::kNew);
  EXPECT_EQ(Find(extra, "nerf", "a", "psnr").verdict, Verdict::kOk);
  EXPECT_TRUE(extra.Passed()) << extra.Text();
}

TEST(RegressTest, RequirementsCompareTwoMethodsOfTheResults) {
  const Baseline base = BaselineOf(Store());
  RegressOptions options;
  options.requirements = {"sharp-oracle>nerf:psnr", "sharp-oracle>nerf:lpips_alex@motion+0.1"};
  RegressReport r = Regress(base, Store(), options);
  ASSERT_EQ(r.requirements.size(), 2u);
  EXPECT_TRUE(r.Passed()) << r.Text();
  EXPECT_DOUBLE_EQ(*r.requirements[0].better_value, 26.5);
  EXPECT_DOUBLE_EQ(*r.requirements[0].worse_value, 21.5);
  // The oracle's LPIPS rises to nerf's: the lower-is-better requirement fails.
  EXPECT_FALSE(Regress(base, Store(0, 0.2), options).Passed());
  // Reversed: nerf does not beat the oracle.
  options.requirements = {"nerf>sharp-oracle:psnr"};
  RegressReport reversed = Regress(base, Store(), options);
  EXPECT_FALSE(reversed.Passed());
  EXPECT_NE(reversed.Text().find("does NOT beat"), std::string::npos) << reversed.Text();
  // A requirement that nothing can evaluate fails rather than passing silently.
  options.requirements = {"ws-nerf>nerf:psnr"};
  RegressReport nothing = Regress(base, Store(), options);
  EXPECT_FALSE(nothing.Passed());
  EXPECT_NE(nothing.Text().find("no dataset has both"), std::string::npos);
  // Requirements stored in the baseline are checked too.
  Baseline with = base;
  with.requirements = {"nerf>sharp-oracle:psnr@motion"};
  EXPECT_FALSE(Regress(with, Store(), {}).Passed());
  const Json j = Regress(with, Store(), {}).ToJson();
  EXPECT_EQ(j["passed"], false);
  EXPECT_EQ(j["requirements"][0]["passed"], false);
}

}  // namespace
}  // namespace wsnerf
