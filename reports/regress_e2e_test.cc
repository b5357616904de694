// End to end, as CI runs it: `wsnerf quick --preset tiny --matrix configs/matrices/tiny.json`
// (the tiny data, the tiny 2D executors, the tiny matrix) and `wsnerf regress` against the
// committed baseline configs/baselines/tiny.json, whose tolerances and must-beat requirements
// travel in the file: sharp-oracle beats nerf on motion PSNR by more than 0.5 dB, and the claims
// the project exists to check, a deblurring method (bad-nerf) beats plain nerf on motion blur in
// PSNR and SSIM, and so does ws-nerf (BAD-NeRF's blur model plus the controller's guide) in PSNR
// by more than 0.15 dB (measured +0.32 on this deterministic seed-0 run; about half of it). A
// broken trainer, blur model, renderer, controller or metric fails here, not only in the slow
// quality test.
//
// The baseline's tolerances, from measured variation of these runs on the CI machine kind
// (README, "Regression tracking"): runs at 1, 2 and 4 threads and repeated runs are
// bit-identical, so the tolerances only have to absorb other platforms: float32 instead of bf16
// matrix products moved PSNR by <= 0.014 dB, SSIM by <= 0.0006 and the real split's NIQE (the
// in-domain 32-px model) by 0.93 (psnr=0.1, ssim=0.01 and niqe=2 leave margins of 7x, 16x and
// 2x); a second training seed moved PSNR by <= 0.03 dB. The sharp-oracle gap was 1.21 dB (seed 0) and 1.25 dB (seed 1)
// against the 0.5 dB required. bad-nerf over nerf (600 iterations each, the trajectory rate of
// the quick preset) was +0.25 dB / +0.041 SSIM here (seed 0), +0.09 dB / +0.023 at training
// seed 1 and +0.07 dB / +0.010 on generator seed 1's scene: the requirement is a strict win in
// PSNR and a 0.005 SSIM margin (half the smallest gap measured), which the deterministic seed-0
// run clears by 0.25 dB and 0.036.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/json_config.h"
#include "core/testing.h"
#include "core/telemetry_file.h"
#include "methods/guide_damping_testing.h"

namespace wsnerf {
namespace {

using testing::Wsnerf;
TEST(RegressE2eTest, TinyMatrixMatchesTheCommittedBaseline) {
  const std::string src = WSNERF_SOURCE_DIR;
  const std::string baseline = src + "/configs/baselines/tiny.json";
  const std::string dir = testing::MakeTempDir("regress_e2e");
  // As `wsnerf quick` runs a matrix: the tiny data (its training scenes too: ws-nerf's 2D
  // executors train on them), `train-deblur` at the tiny preset, then the tiny matrix with the
  // executors handed to ws-nerf, two threads per job as on the 2-core CI machine (results do not
  // depend on the thread count, measured).
  auto r = Wsnerf("quick --preset tiny --matrix " + src + "/configs/matrices/tiny.json --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string runs = dir + "/runs/tiny";
  r = Wsnerf("regress --baseline " + baseline + " --results " + runs +
             " --require 'sharp-oracle>bad-nerf:psnr@motion' --out " + dir + "/regress.json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("PASSED"), std::string::npos) << r.output;
  const Json report = ReadJsonFile(dir + "/regress.json");
  EXPECT_EQ(report["passed"], true);
  // The baseline's four and ours (sharp-oracle 20.77 > bad-nerf 19.83 dB, measured).
  EXPECT_EQ(report["requirements"].size(), 5u);
  // ws-nerf's guide is on (a non-zero guide term) until the controller damps, after the 20%
  // warm-up (measured: from control step 125 of 600, guide on in 12 log windows, off in 47),
  // and exactly off from there, as its telemetry and results.json say.
  const std::string ws = runs + "/motion/scene000/ws-nerf/seed0";
  TelemetryReadOptions read;
  read.require_step = false;
  const testing::GuideDampingTrace trace =
      testing::CheckGuideFollowsDamping(ReadTelemetryFile(ws + "/telemetry.jsonl", read).records);
  EXPECT_GE(trace.damped_from, 120);
  EXPECT_GT(trace.damped_windows, 0);
  EXPECT_EQ(ReadJsonFile(ws + "/results.json")["weights"]["controller"]["final_damped"], true);
  // The real split's NIQE is computed with the in-domain 32-px model, which orders the split's
  // sharp views below its blurry inputs on every view (measured on this data: 29/29, smallest
  // margin +9.0; the official 96-px model: 0/29), and the table says so. ARNIQA stays absent.
  const Json real = ReadJsonFile(runs + "/real/scene000/nerf/seed0/results.json");
  EXPECT_TRUE(real["mean"]["niqe"].is_number()) << real["mean"];
  EXPECT_EQ(real["mean"]["arniqa"], "absent");
  EXPECT_EQ(real["evaluation"]["niqe_block_size"], 32);
  const Json ordering = real["evaluation"]["niqe_model_info"]["real_split_ordering"];
  EXPECT_EQ(ordering["views"], 29);
  EXPECT_EQ(ordering["sharp_below_blurry"], 29);
  EXPECT_GT(ordering["min_margin"].get<double>(), 0.0);
  const std::string table = testing::ReadText(dir + "/tables/table1.md");
  EXPECT_NE(table.find("NIQE (Real): real_split_b32.json"), std::string::npos) << table;
  EXPECT_NE(table.find("32-px blocks, sharp below blurry on 29/29"), std::string::npos) << table;

  // The command's other exits on the same runs (no training): a baseline 1 dB above nerf's
  // PSNR is a regression (1); bad tolerances and a missing baseline are user errors (2).
  Json raised = ReadJsonFile(baseline);
  for (Json& cell : raised["cells"])
    if (cell["method"] == "nerf" && cell["metric"] == "psnr")
      for (auto& [seed, v] : cell["values"].items()) {
        (void)seed;
        v = v.get<double>() + 1.0;
      }
  WriteJsonFile(dir + "/raised.json", raised);
  r = Wsnerf("regress --baseline " + dir + "/raised.json --results " + runs);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("WORSE"), std::string::npos) << r.output;
  r = Wsnerf("regress --baseline " + baseline + " --results " + runs + " --tol psnr=0.1,ssmi=1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'ssmi'"), std::string::npos) << r.output;
  r = Wsnerf("regress --baseline " + dir + "/none.json --results " + runs);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
