#include "reports/reward_signal.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/testing.h"

namespace wsnerf {
namespace {

PlotSeries Series(const std::string& key, std::vector<double> steps, std::vector<double> values) {
  return {key, std::move(steps), std::move(values)};
}

TEST(RewardSignal, PairsCommonStepsAndComparesTheirChanges) {
  std::map<std::string, PlotSeries> s;
  // Quality at every control step (25), PSNR at 0 and every 50: common steps 50, 100, 150, 200.
  s["ctrl_quality"] = Series("ctrl_quality", {25, 50, 75, 100, 150, 200}, {-20, -15, -14, -12, -13, -10});
  s["probe_psnr"] = Series("probe_psnr", {0, 50, 100, 150, 200}, {8, 15, 17, 16.5, 18});
  const RewardSignal r = MeasureRewardSignal(s);
  ASSERT_EQ(r.steps, (std::vector<double>{50, 100, 150, 200}));
  ASSERT_EQ(r.pairs(), 3);
  EXPECT_DOUBLE_EQ(r.quality_deltas[0], 3);
  EXPECT_DOUBLE_EQ(r.psnr_deltas[1], -0.5);
  EXPECT_DOUBLE_EQ(r.sign_agreement, 1.0);
  // Deltas (3, -1, 3) vs (2, -0.5, 1.5): Pearson by hand.
  const double ma = 5.0 / 3, mb = 1.0;
  const double sab = (3 - ma) * 1 + (-1 - ma) * (-1.5) + (3 - ma) * 0.5;
  const double saa = 2 * (3 - ma) * (3 - ma) + (-1 - ma) * (-1 - ma);
  const double sbb = 1 + 2.25 + 0.25;
  EXPECT_NEAR(r.correlation, sab / std::sqrt(saa * sbb), 1e-12);
  (void)mb;
}

TEST(RewardSignal, OppositeSignsNaNsAndMissingKeys) {
  std::map<std::string, PlotSeries> s;
  s["ctrl_quality"] = Series("ctrl_quality", {1, 2, 3, 4}, {4, 3, NAN, 1});
  s["probe_psnr"] = Series("probe_psnr", {1, 2, 3, 4}, {1, 2, 3, 5});
  const RewardSignal r = MeasureRewardSignal(s);
  ASSERT_EQ(r.pairs(), 2);  // step 3 dropped
  EXPECT_DOUBLE_EQ(r.sign_agreement, 0.0);
  EXPECT_TRUE(std::isnan(r.correlation));  // fewer than 3 pairs
  std::map<std::string, PlotSeries> none;
  none["probe_psnr"] = s["probe_psnr"];
  const RewardSignal empty = MeasureRewardSignal(none);
  EXPECT_EQ(empty.pairs(), 0);
  EXPECT_TRUE(std::isnan(empty.sign_agreement));
}

}  // namespace
}  // namespace wsnerf
