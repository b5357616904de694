#include "reports/significance.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

TEST(PairedSignFlipTest, ExactPValuesMatchHandCounts) {
  // 3 pairs: the 8 patterns of +-2 +-1 +-1 give |sum| 4, 2, 2, 0, 0, 2, 2, 4: two reach 4.
  EXPECT_DOUBLE_EQ(PairedSignFlipTest({2, 1, 1}).p_value, 2.0 / 8);
  // All of n pairs on one side: only the observed pattern and its mirror reach it: 2 / 2^n.
  EXPECT_DOUBLE_EQ(PairedSignFlipTest({1, 2, 3, 4, 5}).p_value, 2.0 / 32);  // n = 5: 0.0625
  const PairedTestResult six = PairedSignFlipTest({0.1, 0.3, 0.2, 0.5, 0.1, 0.4});
  EXPECT_DOUBLE_EQ(six.p_value, 2.0 / 64);  // n = 6: below 5%
  EXPECT_TRUE(six.exact);
  EXPECT_EQ(six.pairs, 6);
  EXPECT_NEAR(six.mean_difference, 0.2666666666666667, 1e-12);
  // Differences that cancel: nothing to tell apart.
  EXPECT_DOUBLE_EQ(PairedSignFlipTest({1, -1, 1, -1}).p_value, 1.0);
  EXPECT_DOUBLE_EQ(PairedSignFlipTest({0, 0, 0}).p_value, 1.0);
  // One large difference among small ones of the other sign: {3, -1, -1}: sums 1, 3, 3, 5 and
  // their mirrors; |s| >= 1 for all 8.
  EXPECT_DOUBLE_EQ(PairedSignFlipTest({3, -1, -1}).p_value, 1.0);
  const PairedTestResult none = PairedSignFlipTest({});
  EXPECT_EQ(none.pairs, 0);
  EXPECT_DOUBLE_EQ(none.p_value, 1.0);
}

TEST(PairedSignFlipTest, RandomPatternsBeyondTheExactLimitAreDeterministic) {
  std::vector<double> d(20, 0.5);
  PairedTestOptions exact;
  exact.max_exact_pairs = 20;
  EXPECT_DOUBLE_EQ(PairedSignFlipTest(d, exact).p_value, 2.0 / (1 << 20));
  const PairedTestResult a = PairedSignFlipTest(d);  // 20 > 16: 100,000 random patterns
  EXPECT_FALSE(a.exact);
  EXPECT_LT(a.p_value, 1e-3);
  EXPECT_DOUBLE_EQ(a.p_value, PairedSignFlipTest(d).p_value);
  // Alternating differences: p near 1 either way.
  for (size_t i = 0; i < d.size(); i += 2) d[i] = -0.5;
  EXPECT_GT(PairedSignFlipTest(d).p_value, 0.9);
  PairedTestOptions bad;
  bad.draws = 0;
  EXPECT_THROW(PairedSignFlipTest(d, bad), UserError);
}

}  // namespace
}  // namespace wsnerf
