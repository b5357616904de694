#include "reports/tables.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

RunRecord Record(const std::string& method, const std::string& dataset, const std::string& scene,
                 uint64_t seed, double psnr, Json lpips = 0.2) {
  Json results = {{"method", method}, {"dataset", dataset}, {"scene", scene}, {"seed", seed},
                  {"protocol", "blurrf"},
                  {"mean", {{"psnr", psnr}, {"ssim_deblurnerf", 0.5}, {"lpips_alex", lpips}}}};
  return ParseRunRecord(results, "mem/results.json");
}

TEST(TablesTest, CellsAverageScenesThenTakeTheSpreadOverSeeds) {
  std::vector<RunRecord> records = {
      Record("nerf", "motion", "a", 0, 20), Record("nerf", "motion", "b", 0, 22),  // seed 0: 21
      Record("nerf", "motion", "a", 1, 22), Record("nerf", "motion", "b", 1, 24),  // seed 1: 23
      Record("bad-nerf", "blurrf-like/motion", "a", 0, 25),
      Record("bad-nerf", "defocus", "a", 0, 26, "absent"),
      Record("ws-nerf/no-mamba", "motion", "a", 0, 27),
  };
  Table table = BuildTable(TableOneSpec(), records);
  ASSERT_EQ(table.rows, (std::vector<std::string>{"nerf", "bad-nerf"}));  // no ablations
  const Cell& nerf_psnr = table.cells[0][0];
  EXPECT_EQ(nerf_psnr.seeds, 2);
  EXPECT_EQ(nerf_psnr.scenes, 2);
  EXPECT_DOUBLE_EQ(nerf_psnr.mean, 22.0);
  EXPECT_NEAR(nerf_psnr.std, std::sqrt(2.0), 1e-12);  // sample std of {21, 23}
  EXPECT_DOUBLE_EQ(table.cells[1][0].mean, 25.0);
  EXPECT_TRUE(table.cells[1][5].absent);   // defocus LPIPS of bad-nerf
  EXPECT_TRUE(table.cells[0][3].Empty());  // nerf has no defocus run
  const std::string md = RenderMarkdown(table, std::nullopt);
  EXPECT_NE(md.find("22.00 ± 1.41"), std::string::npos) << md;
  EXPECT_NE(md.find("**25.00**"), std::string::npos) << md;  // best PSNR in bold
  EXPECT_NE(md.find("absent"), std::string::npos);
  const std::string tex = RenderLatex(table);
  EXPECT_NE(tex.find("\\toprule"), std::string::npos);
  EXPECT_NE(tex.find("\\textbf{25.00}"), std::string::npos) << tex;
  EXPECT_NE(RenderCsv(table).find("nerf,motion,psnr,22,1.41421,2,2,ok"), std::string::npos);
  Table ablation = BuildTable(TableTwoSpec(), records);
  EXPECT_DOUBLE_EQ(ablation.cells[1][0].mean, 27.0);  // ws-nerf/no-mamba row
  EXPECT_TRUE(ablation.cells[3][0].Empty());          // full ws-nerf not run
}

// A run whose results.json records random-init or absent weights, in the shapes the trainer
// and the metric evaluator write them (core/weights.h).
RunRecord WithWeights(RunRecord record, Json weights) {
  record.results["metrics"] = {"psnr", "ssim_deblurnerf", "lpips_alex"};
  record.results["weights"] = std::move(weights);
  return ParseRunRecord(record.results, record.path);
}

TEST(TablesTest, CellsComputedWithWeightsThatWereNotRealAreMarkedInEveryFormat) {
  const Json real_lpips = {{"file", "/m/lpips_alex.safetensors"}, {"sha256", "ab"}};
  const std::vector<RunRecord> records = {
      // ws-nerf with random DINOv2: every one of its cells carries the mark.
      WithWeights(Record("ws-nerf", "motion", "a", 0, 25),
                  {{"psnr", "none"}, {"lpips_alex", real_lpips},
                   {"dinov2", {{"random-init", true}, {"seed", 0}}}}),
      // nerf with absent LPIPS weights: its LPIPS cell says absent; PSNR and SSIM are real.
      WithWeights(Record("nerf", "motion", "a", 0, 21, "absent"),
                  {{"psnr", "none"}, {"lpips_alex", "absent"}, {"controller", "none"}}),
      WithWeights(Record("bad-nerf", "motion", "a", 0, 23),
                  {{"psnr", "none"}, {"lpips_alex", real_lpips}, {"controller", "none"}}),
  };
  const Table table = BuildTable(TableOneSpec(), records);
  ASSERT_EQ(table.rows, (std::vector<std::string>{"ws-nerf", "nerf", "bad-nerf"}));
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(table.cells[0][c].not_real, (std::set<std::string>{"DINOv2 random-init"})) << c;
    EXPECT_TRUE(table.cells[2][c].not_real.empty()) << c;
  }
  EXPECT_TRUE(table.cells[1][0].not_real.empty());  // nerf PSNR: another metric's weights
  // Its LPIPS cell says "absent" itself: no value was computed, so there is nothing to mark.
  EXPECT_TRUE(table.cells[1][2].absent);
  EXPECT_TRUE(table.cells[1][2].not_real.empty());

  const std::string md = RenderMarkdown(table, std::nullopt);
  EXPECT_NE(md.find("**25.00‡**"), std::string::npos) << md;
  EXPECT_NE(md.find("23.00† |"), std::string::npos) << md;  // bad-nerf: only the dagger
  EXPECT_EQ(md.find("23.00†‡"), std::string::npos) << md;
  EXPECT_NE(md.find("‡ = computed with weights that were not real"), std::string::npos) << md;
  EXPECT_NE(md.find("ws-nerf: DINOv2 random-init"), std::string::npos) << md;
  const std::string tex = RenderLatex(table);
  EXPECT_NE(tex.find("25.00$^\\ddagger$"), std::string::npos) << tex;
  EXPECT_EQ(tex.find("23.00$^\\ddagger$"), std::string::npos) << tex;
  const std::string csv = RenderCsv(table);
  EXPECT_NE(csv.find(",not_real\n"), std::string::npos);
  EXPECT_NE(csv.find("ws-nerf,motion,psnr,25,0,1,1,ok,1,0,,0,0,DINOv2 random-init\n"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find("bad-nerf,motion,psnr,23,0,1,1,ok,0,1,1,1,0,\n"), std::string::npos) << csv;
  const std::string per_scene = RenderPerSceneMarkdown(records, {});
  EXPECT_NE(per_scene.find("| motion | a | ws-nerf‡ |"), std::string::npos) << per_scene;
  EXPECT_NE(per_scene.find("| motion | a | bad-nerf |"), std::string::npos) << per_scene;
}

TEST(TablesTest, DatasetGroupsAndPaperNumbers) {
  EXPECT_EQ(DatasetGroup("motion"), "motion");
  EXPECT_EQ(DatasetGroup("blurrf-sb"), "sb");
  EXPECT_EQ(DatasetGroup("synth/defocus"), "defocus");
  EXPECT_EQ(DatasetGroup("llff"), "");
  const auto paper = ReadPaperTables(std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json");
  ASSERT_TRUE(paper.has_value());
  Table table = BuildTable(TableOneSpec(), {Record("bad-nerf", "motion", "a", 0, 25)});
  const std::string md = RenderMarkdown(table, paper);
  EXPECT_NE(md.find("| BAD-NeRF | bad-nerf | 21.74 |"), std::string::npos) << md;
  EXPECT_FALSE(ReadPaperTables("/nonexistent.json").has_value());
}

TEST(TablesTest, ResultStoreValidatesFilesAndWritesAllFormats) {
  const std::string dir = testing::MakeTempDir("tables");
  WriteJsonFile(dir + "/runs/a/results.json",
                {{"method", "nerf"}, {"dataset", "motion"}, {"scene", "s"}, {"seed", 0},
                 {"protocol", "blurrf"}, {"mean", {{"psnr", 20.5}}}});
  // A superseded run (earlier config of the same cell) is kept on disk but not reported.
  WriteJsonFile(dir + "/runs/a/superseded/0123456789ab/results.json",
                {{"method", "nerf"}, {"dataset", "motion"}, {"scene", "s"}, {"seed", 0},
                 {"protocol", "blurrf"}, {"mean", {{"psnr", 10.0}}}});
  std::vector<RunRecord> records = CollectResults(dir + "/runs");
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].mean["psnr"], 20.5);
  WriteTables(records, dir + "/tables", std::nullopt);
  for (const char* f : {"table1.md", "table1.tex", "table1.csv", "table2.md", "per_scene.md"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/tables/" + f)) << f;
  WriteJsonFile(dir + "/runs/b/results.json", {{"method", "nerf"}, {"mean", {{"psnr", "x"}}}});
  try {
    CollectResults(dir + "/runs");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/runs/b/results.json");
  }
  WriteFileAtomic(dir + "/runs/b/results.json", "{not json");
  EXPECT_THROW(CollectResults(dir + "/runs"), FileError);
  std::filesystem::remove_all(dir);
}

// 3 scenes x 2 seeds = 6 pairs. methods[0] is the reference; methods[1] is 1 dB below it on
// every pair: the sign-flip test's p is 2/64 (significant, no dagger); methods[2] differs by
// -0.01, +0.005 alternately: p = 40/64 (dagger); methods[3], when given, is 1 dB above.
std::vector<RunRecord> PairedStore(const std::vector<std::string>& methods) {
  std::vector<RunRecord> records;
  int k = 0;
  for (uint64_t seed : {0, 1})
    for (const char* scene : {"a", "b", "c"}) {
      const double base = 20 + seed + (scene[0] - 'a');
      const double wiggle = (k++ % 2 == 0) ? -0.01 : 0.005;
      records.push_back(Record(methods[0], "motion", scene, seed, base));
      records.push_back(Record(methods[1], "motion", scene, seed, base - 1.0));
      records.push_back(Record(methods[2], "motion", scene, seed, base + wiggle));
      if (methods.size() > 3) records.push_back(Record(methods[3], "motion", scene, seed, base + 1));
    }
  return records;
}

TEST(TablesTest, PairedTestMarksCellsTheBestCannotBeToldFrom) {
  Table table = BuildTable(TableOneSpec(), PairedStore({"best", "good", "close"}));
  ASSERT_EQ(table.rows, (std::vector<std::string>{"best", "good", "close"}));
  const Cell& best = table.cells[0][0];
  EXPECT_TRUE(best.reference);
  EXPECT_FALSE(best.p_value.has_value());
  EXPECT_EQ(table.cells[1][0].pairs, 6);
  EXPECT_DOUBLE_EQ(*table.cells[1][0].p_value, 2.0 / 64);
  EXPECT_FALSE(table.cells[1][0].NotSignificant());
  EXPECT_DOUBLE_EQ(*table.cells[2][0].p_value, 40.0 / 64);
  EXPECT_TRUE(table.cells[2][0].NotSignificant());
  const std::string md = RenderMarkdown(table, std::nullopt);
  // Seed counts on every cell with more than one seed; the dagger only on "close".
  EXPECT_NE(md.find("| best | **21.50 ± 0.71 (n=2)** |"), std::string::npos) << md;
  EXPECT_NE(md.find("| good | 20.50 ± 0.71 (n=2) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| close | 21.50 ± 0.71 (n=2)† |"), std::string::npos) << md;
  EXPECT_NE(md.find("paired sign-flip permutation test"), std::string::npos) << md;
  const std::string tex = RenderLatex(table);
  EXPECT_NE(tex.find("21.50$\\pm$0.71\\,(2)$^\\dagger$"), std::string::npos) << tex;
  EXPECT_NE(tex.find("% $^\\dagger$ = not significantly"), std::string::npos) << tex;
  const std::string csv = RenderCsv(table);
  EXPECT_NE(csv.find("best,motion,psnr,21.5,0.707107,2,3,ok,1,0,,0"), std::string::npos) << csv;
  EXPECT_NE(csv.find("good,motion,psnr,20.5,0.707107,2,3,ok,0,6,0.03125,0"), std::string::npos);
  EXPECT_NE(csv.find("close,motion,psnr,21.4975,0.710642,2,3,ok,0,6,0.625,1"), std::string::npos)
      << csv;
}

TEST(TablesTest, TableTwoComparesWithTheFullModelEvenWhenAnAblationIsBest) {
  Table table = BuildTable(TableTwoSpec(), PairedStore({"ws-nerf", "ws-nerf/no-world-state",
                                                        "ws-nerf/no-fusion", "ws-nerf/no-mamba"}));
  ASSERT_EQ(table.rows[1], "ws-nerf/no-mamba");
  ASSERT_EQ(table.rows[3], "ws-nerf");
  EXPECT_TRUE(table.cells[3][0].reference);
  EXPECT_DOUBLE_EQ(*table.cells[0][0].p_value, 2.0 / 64);   // no-world-state, 1 dB below
  EXPECT_DOUBLE_EQ(*table.cells[1][0].p_value, 2.0 / 64);   // no-mamba, 1 dB above: best
  EXPECT_DOUBLE_EQ(*table.cells[2][0].p_value, 40.0 / 64);  // no-fusion ties
  EXPECT_TRUE(table.cells[2][0].NotSignificant());
  EXPECT_TRUE(table.cells[0][3].Empty());  // no defocus runs: no test
  EXPECT_FALSE(table.cells[0][3].p_value.has_value());
  const std::string md = RenderMarkdown(table, std::nullopt);
  EXPECT_NE(md.find("| ws-nerf/no-mamba | **22.50 ± 0.71 (n=2)** |"), std::string::npos) << md;
  EXPECT_NE(md.find("from ws-nerf (the full model)"), std::string::npos) << md;
  // A single pair can never be significant: marked, as it should be.
  Table one = BuildTable(TableOneSpec(), {Record("a", "motion", "s", 0, 25),
                                          Record("b", "motion", "s", 0, 20)});
  EXPECT_EQ(one.cells[1][0].pairs, 1);
  EXPECT_TRUE(one.cells[1][0].NotSignificant());
  EXPECT_NE(RenderMarkdown(one, std::nullopt).find("20.00†"), std::string::npos);
}

TEST(TablesTest, EveryPaperRowHasItsNativeOrExternalMethod) {
  const Json paper = ReadJsonFile(std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json");
  for (const char* external : {"external:deblur-nerf", "external:bad-nerf", "external:dp-nerf",
                               "external:exblurf", "external:pdrf", "external:deblurring-3dgs",
                               "external:bags", "external:deepdeblurrf"}) {
    const std::string row = PaperRowName(external, "table_results");
    EXPECT_TRUE(paper["table_results"].contains(row)) << external << " -> '" << row << "'";
  }
  EXPECT_EQ(PaperRowName("bad-nerf", "table_results"), PaperRowName("external:bad-nerf", "table_results"));
  EXPECT_EQ(PaperRowName("ws-nerf/no-mamba", "table_ablation"), "w/o Mamba");
  EXPECT_EQ(PaperRowName("nerf", "table_results"), "");
  // Both runs of one method stand beside its paper row.
  Table table = BuildTable(TableOneSpec(), {Record("bad-nerf", "motion", "a", 0, 25),
                                            Record("external:bad-nerf", "motion", "a", 0, 24)});
  EXPECT_NE(RenderMarkdown(table, paper).find("| BAD-NeRF | bad-nerf, external:bad-nerf |"),
            std::string::npos)
      << RenderMarkdown(table, paper);
}

// Failed jobs (failed.json, e.g. COLMAP views that did not register) are shown, not dropped:
// a cell whose every job failed reads "failed" (a method with no run at all still gets its
// row), a cell with some runs counts the failures, and every format names them; the result
// store reports a run folder that holds failed.json as failed, not its stale results.json.
TEST(TablesTest, FailedJobsShowAsFailedWithTheirErrors) {
  const std::string dir = testing::MakeTempDir("tables_failed");
  auto results = [](const std::string& method, const std::string& scene) {
    return Json{{"method", method}, {"dataset", "motion"}, {"scene", scene}, {"seed", 0},
                {"protocol", "blurrf"}, {"mean", {{"psnr", 20.5}}}};
  };
  WriteJsonFile(dir + "/runs/motion/a/nerf/seed0/results.json", results("nerf", "a"));
  // A stale results.json of an earlier config beside the latest attempt's failure.
  WriteJsonFile(dir + "/runs/motion/b/nerf/seed0/results.json", results("nerf", "b"));
  FailedRun f;
  f.method = "nerf";
  f.dataset = "motion";
  f.scene = "b";
  f.stage = "colmap";
  f.error = "colmap: 3 of 34 views did not register: 003, 010, 017";
  WriteFailedRun(dir + "/runs/motion/b/nerf/seed0", f);
  f.method = "bad-nerf";
  f.scene = "a";
  f.stage = "train";
  f.error = "error: out of memory (exit code 1)";
  WriteFailedRun(dir + "/runs/motion/a/bad-nerf/seed0", f);
  const std::vector<RunRecord> records = CollectResults(dir + "/runs");
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].scene, "a");
  const std::vector<FailedRun> failures = CollectFailures(dir + "/runs");
  ASSERT_EQ(failures.size(), 2u);
  EXPECT_EQ(failures[0].method, "bad-nerf");
  EXPECT_EQ(failures[1].error, "colmap: 3 of 34 views did not register: 003, 010, 017");
  EXPECT_EQ(failures[1].path, dir + "/runs/motion/b/nerf/seed0/failed.json");

  Table table = BuildTable(TableOneSpec(), records, failures);
  ASSERT_EQ(table.rows, (std::vector<std::string>{"nerf", "bad-nerf"}));
  EXPECT_EQ(table.cells[0][0].failed, 1);
  EXPECT_EQ(table.cells[0][0].seeds, 1);
  EXPECT_DOUBLE_EQ(table.cells[0][0].mean, 20.5);  // scene a only
  EXPECT_TRUE(table.cells[1][0].Empty());
  EXPECT_EQ(table.cells[1][0].failed, 1);
  EXPECT_EQ(table.cells[0][3].failed, 0);  // defocus: nothing failed there
  const std::string md = RenderMarkdown(table, std::nullopt);
  EXPECT_NE(md.find("| nerf | **20.50 (1 failed)** |"), std::string::npos) << md;
  EXPECT_NE(md.find("| bad-nerf | failed |"), std::string::npos) << md;
  EXPECT_NE(md.find("- motion/b nerf seed 0 (colmap): colmap: 3 of 34 views did not register: 003, 010, 017"),
            std::string::npos)
      << md;
  EXPECT_NE(RenderLatex(table).find("bad-nerf & failed"), std::string::npos) << RenderLatex(table);
  const std::string csv = RenderCsv(table);
  EXPECT_NE(csv.find(",not_significant,failed,not_real\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("bad-nerf,motion,psnr,,,0,0,failed,0,0,,0,1,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("nerf,motion,psnr,20.5,0,1,1,ok,"), std::string::npos) << csv;
  const std::string per_scene = RenderPerSceneMarkdown(records, failures);
  EXPECT_NE(per_scene.find("| motion | b | nerf | 0 | failed |"), std::string::npos) << per_scene;
  EXPECT_NE(per_scene.find("(train): error: out of memory"), std::string::npos) << per_scene;
  // Without failures nothing changes: no list, '-' for the missing run.
  const std::string plain = RenderMarkdown(BuildTable(TableOneSpec(), records), std::nullopt);
  EXPECT_EQ(plain.find("Failed jobs"), std::string::npos);
  EXPECT_EQ(plain.find("failed"), std::string::npos) << plain;
  // A job attempted again loses its failure.
  ClearFailedRun(dir + "/runs/motion/b/nerf/seed0");
  EXPECT_EQ(CollectResults(dir + "/runs").size(), 2u);
  EXPECT_EQ(CollectFailures(dir + "/runs").size(), 1u);
  std::filesystem::remove_all(dir);
}

// The NIQE column's note names the model and block size of the runs behind it (results.json
// "evaluation"), with the ordering check when the model carries one; columns without NIQE and
// runs without the record add nothing.
TEST(TablesTest, TheNiqeColumnSaysWhichModelAndBlockSizeScoredIt) {
  Json in_domain = {{"method", "nerf"}, {"dataset", "real"}, {"scene", "a"}, {"seed", uint64_t{0}},
                    {"protocol", "real"}, {"mean", {{"niqe", 6.5}, {"arniqa", "absent"}}},
                    {"evaluation",
                     {{"niqe_model", "/d/niqe/real_split_b32.json"},
                      {"niqe_block_size", 32},
                      {"niqe_model_info",
                       {{"fitted_on", "the sharp GT of the generator's training scenes"},
                        {"real_split_ordering", {{"views", 29}, {"sharp_below_blurry", 28}}}}}}}};
  Json official = in_domain;
  official["method"] = "bad-nerf";
  official["evaluation"] = {{"niqe_model", "default"}, {"niqe_block_size", 96}};
  const std::vector<RunRecord> records = {ParseRunRecord(in_domain, "a/results.json"),
                                          ParseRunRecord(official, "b/results.json"),
                                          Record("nerf", "motion", "a", 0, 21)};
  const Table table = BuildTable(TableOneSpec(), records);
  const std::string note = ScoringNote(table);
  EXPECT_NE(note.find("NIQE (Real): official pristine model, 96-px blocks; real_split_b32.json "
                      "(fitted on the sharp GT of the generator's training scenes), 32-px blocks, "
                      "sharp below blurry on 28/29 of the split's views."),
            std::string::npos)
      << note;
  EXPECT_EQ(note.find("PSNR"), std::string::npos) << note;
  EXPECT_NE(RenderMarkdown(table, std::nullopt).find(note), std::string::npos);
  EXPECT_NE(RenderLatex(table).find("% " + note), std::string::npos);
  EXPECT_EQ(NiqeScoring(Record("nerf", "motion", "a", 0, 21).results), "");
  EXPECT_EQ(ScoringNote(BuildTable(TableOneSpec(), {Record("nerf", "motion", "a", 0, 21)})), "");
}

}  // namespace
}  // namespace wsnerf
