#include "core/progress.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "core/seed.h"

#include <ATen/ATen.h>

namespace wsnerf {
namespace {

TEST(ProgressTest, LineHasStepPercentRateAndEta) {
  const std::string line = Progress::FormatLine("train", 250, 1000, 10.0, "it", "loss 0.1");
  EXPECT_EQ(line, "train 250/1000 (25%) 25.0 it/s ETA 30.0s | loss 0.1");
  EXPECT_EQ(Progress::FormatLine("gen", 4, 4, 125.0, "views", ""),
            "gen 4/4 (100%) 0.0 views/s elapsed 2m05s");
  EXPECT_EQ(FormatDuration(3725), "1h02m");
}

TEST(ProgressTest, PlainLinesWhenNotATerminal) {
  FILE* out = std::tmpfile();
  Progress progress("job", 10, "it", out);
  progress.Update(1, "a");
  progress.Update(2, "b");  // within min_interval_s: suppressed
  progress.Finish("done");
  std::rewind(out);
  char buffer[512] = {0};
  const size_t n = std::fread(buffer, 1, sizeof(buffer) - 1, out);
  std::fclose(out);
  const std::string text(buffer, n);
  EXPECT_NE(text.find("job 1/10 (10%)"), std::string::npos);
  EXPECT_EQ(text.find("job 2/10"), std::string::npos);
  EXPECT_NE(text.find("job 10/10 (100%)"), std::string::npos);
  EXPECT_EQ(text.find('\r'), std::string::npos);
}

TEST(SeedTest, StreamsAreReproducibleAndIndependent) {
  auto a = MakeRng(7, "noise"), b = MakeRng(7, "noise"), c = MakeRng(7, "poses");
  const uint64_t first = a();
  EXPECT_EQ(first, b());
  EXPECT_NE(first, c());
  SeedEverything(3);
  at::Tensor x = at::rand({4});
  SeedEverything(3);
  EXPECT_TRUE(at::equal(x, at::rand({4})));
}

}  // namespace
}  // namespace wsnerf
