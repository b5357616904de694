#include "reports/matrix_progress.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

// A telemetry.jsonl as the trainer writes it: a regular line every 10 steps, events between.
void WriteTelemetry(const std::string& path, int64_t last_step, double rays_per_s,
                    const std::string& tail = "") {
  std::ofstream out(path, std::ios::trunc);
  out << R"({"step":0,"probe_psnr":9.0,"rays_per_s":0.0,"train_seconds":0.0})" << "\n";
  for (int64_t s = 10; s <= last_step; s += 10) {
    out << fmt::format(R"({{"step":{},"loss":0.01,"rays_per_s":{},"train_seconds":{}}})", s,
                       rays_per_s, 0.1 * s)
        << "\n";
    if (s % 50 == 0) out << fmt::format(R"({{"step":{},"event":"probe","reward":0.5}})", s) << "\n";
  }
  out << tail;
}

MatrixProgress::JobInfo Info(const std::string& method, int64_t total, const std::string& dir = "") {
  return {method, "motion", "scene000", 0, total, dir};
}

TEST(TelemetryTailTest, ReadsTheLastRegularRecordAndSkipsEventsAndATornLine) {
  const std::string dir = testing::MakeTempDir("telemetry_tail");
  const std::string path = dir + "/telemetry.jsonl";
  EXPECT_FALSE(ReadTelemetryTail(path).has_value());  // not written yet
  WriteTelemetry(path, 100, 20000, R"({"step":110,"loss":0.0)");  // a half-written line
  auto snapshot = ReadTelemetryTail(path);
  ASSERT_TRUE(snapshot.has_value());
  EXPECT_EQ(snapshot->step, 100);  // the event line after it and the torn line are skipped
  EXPECT_DOUBLE_EQ(snapshot->train_seconds, 10.0);
  EXPECT_DOUBLE_EQ(snapshot->rays_per_s, 20000);
  // Only the start record: step 0, no rate yet.
  WriteTelemetry(path, 0, 0);
  snapshot = ReadTelemetryTail(path);
  ASSERT_TRUE(snapshot.has_value());
  EXPECT_EQ(snapshot->step, 0);
  EXPECT_EQ(snapshot->rays_per_s, 0);
  // A long file: only its tail is read, from a line boundary.
  WriteTelemetry(path, 20000, 1500);
  ASSERT_GT(fs::file_size(path), 100000u);
  snapshot = ReadTelemetryTail(path);
  ASSERT_TRUE(snapshot.has_value());
  EXPECT_EQ(snapshot->step, 20000);
  EXPECT_DOUBLE_EQ(snapshot->rays_per_s, 1500);
  // A file older than the job (an earlier run's) is not read as the job's progress.
  fs::last_write_time(path, fs::file_time_type::clock::now() - std::chrono::hours(1));
  EXPECT_FALSE(ReadTelemetryTail(path, fs::file_time_type::clock::now()).has_value());
  EXPECT_TRUE(
      ReadTelemetryTail(path, fs::file_time_type::clock::now() - std::chrono::hours(2)).has_value());
  fs::remove_all(dir);
}

TEST(MatrixProgressTest, JobAndMatrixEtaAndTheLine) {
  MatrixProgress p({Info("nerf", 100), Info("bad-nerf", 200)}, /*slots=*/1);
  p.Start(0, 0);
  EXPECT_EQ(p.Line(2), "[1/2] nerf motion/scene000 seed 0: starting (2.0s) | "
                       "matrix 0/2 finished, ETA ?");
  EXPECT_TRUE(std::isnan(p.MatrixRemaining(2)));  // nothing has advanced yet
  p.Observe(0, 5, {0, 0, 0});  // set-up took 5 s
  EXPECT_TRUE(std::isnan(p.JobRemaining(0, 6)));  // at step 0 no rate is known anywhere
  EXPECT_EQ(p.Line(6), "[1/2] nerf motion/scene000 seed 0: step 0/100 (0%) - rays/s ETA ? | "
                       "matrix 0/2 finished, ETA ?");
  p.Observe(0, 15, {50, 8.0, 20000});  // wall clock: 10 s for 50 steps
  EXPECT_NEAR(p.JobRemaining(0, 15), 50 * 0.2, 1e-9);
  // The pending bad-nerf: no job of its method yet, so the mean rate: 200 * 0.2 s.
  EXPECT_NEAR(p.MatrixRemaining(15), 10 + 40, 1e-9);
  EXPECT_EQ(p.Line(15), "[1/2] nerf motion/scene000 seed 0: step 50/100 (50%) 20.0k rays/s "
                        "ETA 10.0s | matrix 0/2 finished, ETA 50.0s");
  EXPECT_NEAR(p.JobRemaining(0, 17), 8, 1e-9);  // counts down between telemetry lines
  p.Observe(0, 25, {100, 18.0, 20000});
  EXPECT_EQ(p.Line(27), "[1/2] nerf motion/scene000 seed 0: rendering and evaluating (2.0s) | "
                        "matrix 0/2 finished, ETA 40.0s");
  p.Finish(0, 29, true);  // 4 s to render and evaluate
  p.Start(1, 29);
  // Set-up 5 s + 200 steps at the mean rate + 4 s.
  EXPECT_NEAR(p.MatrixRemaining(29), 5 + 40 + 4, 1e-9);
  EXPECT_EQ(p.Line(29), "[2/2] bad-nerf motion/scene000 seed 0: starting (0.0s) | "
                        "matrix 1/2 finished, ETA 49.0s");
  p.Observe(1, 34, {0, 0, 0});
  p.Observe(1, 54, {50, 25, 9000});  // bad-nerf is slower: 0.4 s per step
  EXPECT_NEAR(p.JobRemaining(1, 54), 150 * 0.4 + 4, 1e-9);
  EXPECT_EQ(p.Line(54), "[2/2] bad-nerf motion/scene000 seed 0: step 50/200 (25%) 9.0k rays/s "
                        "ETA 1m04s | matrix 1/2 finished, ETA 1m04s");
  p.Finish(1, 120, true);
  EXPECT_EQ(p.finished(), 2u);
  EXPECT_EQ(p.Line(120), "matrix 2/2 finished, ETA 0.0s");
}

TEST(MatrixProgressTest, MatrixEtaUsesEachMethodsRateAndTheParallelSlots) {
  MatrixProgress p({Info("nerf", 100), Info("ws-nerf", 100), Info("nerf", 100), Info("ws-nerf", 100)},
                   /*slots=*/2);
  p.Start(0, 0);
  p.Start(1, 0);
  p.Observe(0, 0, {0, 0, 0});
  p.Observe(1, 0, {0, 0, 0});
  p.Observe(0, 10, {50, 10, 1000});  // nerf 0.2 s/step: 10 s left
  p.Observe(1, 10, {10, 10, 100});   // ws-nerf 1 s/step: 90 s left
  // Job 2 (nerf, 20 s) goes to the slot free at 10 s, job 3 (ws-nerf, 100 s) after it at 30 s.
  EXPECT_NEAR(p.MatrixRemaining(10), std::max(90.0, 10 + 20 + 100.0), 1e-9);
  const std::string line = p.Line(10);
  EXPECT_NE(line.find("[1/4] nerf motion/scene000 seed 0: step 50/100 (50%) 1.0k rays/s ETA 10.0s; "
                      "[2/4] ws-nerf motion/scene000 seed 0: step 10/100 (10%) 100 rays/s ETA 1m30s"),
            std::string::npos)
      << line;
  EXPECT_NE(line.find("| matrix 0/4 finished, ETA 2m10s"), std::string::npos) << line;
}

TEST(MatrixProgressTest, PollReadsTheJobsTelemetryAndIgnoresAStaleFile) {
  const std::string dir = testing::MakeTempDir("matrix_progress_poll");
  const std::string path = dir + "/telemetry.jsonl";
  WriteTelemetry(path, 290, 5000);  // left by an earlier run of this folder
  fs::last_write_time(path, fs::file_time_type::clock::now() - std::chrono::minutes(10));
  MatrixProgress p({Info("nerf", 300, dir)}, 1);
  p.Start(0, 0);
  p.Poll(1);
  EXPECT_NE(p.Line(1).find("starting"), std::string::npos) << p.Line(1);
  WriteTelemetry(path, 30, 12000);  // the new child's
  p.Poll(2);
  // First reading: the trainer's clock, 3 s for 30 steps.
  EXPECT_NE(p.Line(2).find("step 30/300 (10%) 12.0k rays/s ETA 27.0s"), std::string::npos)
      << p.Line(2);
  fs::remove_all(dir);
}

TEST(StatusLineTest, PlainLinesAtMostEveryInterval) {
  FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    StatusLine slow(f, 30);
    EXPECT_FALSE(slow.tty());
    slow.Show("not yet");              // within 30 s of the start
    slow.Show("forced", /*force=*/true);
    slow.Clear();
    StatusLine fast(f, 0);
    fast.Show("now");
  }
  std::rewind(f);
  std::string text(256, '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  EXPECT_EQ(text, "forced\nnow\n");
}

}  // namespace
}  // namespace wsnerf
