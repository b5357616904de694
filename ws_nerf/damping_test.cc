#include "ws_nerf/damping.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "core/error.h"

namespace wsnerf {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Options where only the EMA trigger can fire, at epsilon 0 (damping means "the smoothed
// reward is falling", which keeps the hand-computed sequences below short), warm-up off.
DampingOptions EmaOnly() {
  DampingOptions o;
  o.epsilon = 0.0;
  o.delta = kInf;
  o.warmup_fraction = 0.0;
  return o;
}

TEST(DampingTest, SteadyPositiveRewardNeverDamps) {
  // Default options (epsilon 1, delta 1): a steady gain of 1.5 reward units per control step is
  // progress, neither a stall nor an oscillation.
  DampingOptions o;
  o.warmup_fraction = 0.0;
  Damping damping(o);
  for (int t = 0; t < 50; ++t) {
    EXPECT_FALSE(damping.Update(1.5, 100 + t, 200));
    EXPECT_DOUBLE_EQ(damping.Confidence(0.7), 0.7);
  }
  EXPECT_DOUBLE_EQ(damping.rbar(), 1.5);
  EXPECT_DOUBLE_EQ(damping.variance(), 0.0);
  EXPECT_EQ(damping.control_steps(), 50);
  EXPECT_EQ(damping.damping_start_step(), -1);
}

TEST(DampingTest, TriggersWhenTheEmaFallsUnderEpsilon) {
  // Rbar starts at the first reward (1); after k rewards of -1 it is 2 * 0.9^k - 1, which is
  // 0.0629 at k = 6 and -0.0434 at k = 7: damping starts with the 7th negative reward.
  Damping damping(EmaOnly());
  for (int t = 0; t < 3; ++t) EXPECT_FALSE(damping.Update(1.0, t, 100));
  EXPECT_DOUBLE_EQ(damping.rbar(), 1.0);
  for (int k = 1; k <= 7; ++k) {
    const bool damped = damping.Update(-1.0, 10 + k, 100);
    EXPECT_NEAR(damping.rbar(), 2.0 * std::pow(0.9, k) - 1.0, 1e-12) << k;
    EXPECT_EQ(damped, k == 7) << k;
  }
  EXPECT_EQ(damping.damping_start_step(), 17);
  // The variance trigger alone stays off here; epsilon moves the threshold: with epsilon 0.1
  // the same sequence damps at k = 6 (0.0629 < 0.1).
  DampingOptions o = EmaOnly();
  o.epsilon = 0.1;
  Damping earlier(o);
  for (int t = 0; t < 3; ++t) earlier.Update(1.0, t, 100);
  for (int k = 1; k <= 6; ++k) EXPECT_EQ(earlier.Update(-1.0, 10 + k, 100), k == 6) << k;
}

TEST(DampingTest, StalledPositiveRewardDampsAtTheDefaultEpsilon) {
  // The guard against late over-correction: the reward stays positive (the field still
  // improves a little) but the gain stalls. Rbar starts at 3 and after k rewards of 0.5 is
  // 0.5 + 2.5 * 0.9^k: 1.0147 at k = 15, 0.9633 at k = 16, so the default epsilon of 1 damps
  // from the 16th stalled reward on (the variance trigger is off here; with it on, the jump
  // from 3 to 0.5 alone would count as oscillation).
  DampingOptions o;
  ASSERT_EQ(o.epsilon, 1.0);
  o.delta = kInf;
  o.warmup_fraction = 0.0;
  Damping damping(o);
  EXPECT_FALSE(damping.Update(3.0, 0, 100));
  for (int k = 1; k <= 20; ++k) {
    const bool damped = damping.Update(0.5, k, 100);
    EXPECT_NEAR(damping.rbar(), 0.5 + 2.5 * std::pow(0.9, k), 1e-12) << k;
    EXPECT_EQ(damped, k >= 16) << k;
  }
  EXPECT_EQ(damping.damping_start_step(), 16);
  // At epsilon 0 the same stall never damps: only a falling reward would.
  o.epsilon = 0.0;
  Damping falling_only(o);
  for (int k = 0; k <= 20; ++k) EXPECT_FALSE(falling_only.Update(k == 0 ? 3.0 : 0.5, k, 100));
}

TEST(DampingTest, TriggersWhenTheVarianceExceedsDelta) {
  // Rewards alternating 3, -1: the EMA stays positive (it starts at 3 and tends to ~1), but
  // the population variance of {3, -1} is 4 > delta = 1 from the second reward on.
  DampingOptions o;
  o.epsilon = 0.0;  // the calm sequence's EMA (~1) must not trigger: only the variance is tested
  o.variance_window = 4;
  o.delta = 1.0;
  o.warmup_fraction = 0.0;
  Damping damping(o);
  EXPECT_FALSE(damping.Update(3.0, 0, 100));
  EXPECT_DOUBLE_EQ(damping.variance(), 0.0);
  for (int t = 1; t < 10; ++t) {
    EXPECT_TRUE(damping.Update(t % 2 ? -1.0 : 3.0, t, 100)) << t;
    EXPECT_GT(damping.rbar(), 0.5);
    EXPECT_DOUBLE_EQ(damping.variance(), (t == 2) ? 32.0 / 9.0 : 4.0) << t;
  }
  // A smaller oscillation, 1.5 / 0.5 (variance 0.25 < 1), never damps.
  Damping calm(o);
  for (int t = 0; t < 20; ++t) EXPECT_FALSE(calm.Update(t % 2 ? 0.5 : 1.5, t, 100)) << t;
  EXPECT_DOUBLE_EQ(calm.variance(), 0.25);
}

TEST(DampingTest, NoDampingDuringWarmUp) {
  // Negative rewards throughout; warm-up is the first half of 100 iterations (control every 10).
  DampingOptions o = EmaOnly();
  o.warmup_fraction = 0.5;
  Damping damping(o);
  for (int step = 10; step <= 80; step += 10) {
    EXPECT_EQ(damping.Update(-1.0, step, 100), step >= 50) << step;
    if (step >= 50) EXPECT_DOUBLE_EQ(damping.rbar(), -1.0);
  }
  EXPECT_EQ(damping.damping_start_step(), 50);
  EXPECT_EQ(damping.control_steps(), 4);  // 50, 60, 70, 80: the warm-up rewards are not counted
  // The warm-up rewards stay out of Rbar and the window: a field's large early gains (+10) do not
  // hide a fall after warm-up (Rbar starts at -0.1, so damping starts at once) nor count as
  // oscillation.
  DampingOptions v = o;
  v.delta = 1.0;
  Damping late(v);
  for (int step = 10; step < 50; step += 10) EXPECT_FALSE(late.Update(10.0, step, 100)) << step;
  EXPECT_TRUE(late.Update(-0.1, 50, 100));
  EXPECT_DOUBLE_EQ(late.rbar(), -0.1);
  EXPECT_DOUBLE_EQ(late.variance(), 0.0);
  EXPECT_EQ(late.damping_start_step(), 50);
}

TEST(DampingTest, ConfidenceDecaysWhileDampedAndResumesFromTheDecayedValue) {
  // beta = 0 makes Rbar = R_t, so damping is exactly "R_t < 0". lambda = mu = 0.5.
  DampingOptions o = EmaOnly();
  o.beta = 0.0;
  o.decay_rate = 0.5;
  o.recovery_rate = 0.5;
  Damping damping(o);
  const std::vector<double> rewards = {1, -1, -1, -1, 1, 1, 1, 1, 1, 1};
  const std::vector<double> raw = {0.6, 0.8, 0.9, 0.2, 0.9, 0.9, 0.9, 0.9, 0.9, 0.95};
  const double c0 = 0.8;  // C_{t0}: the undamped value at the trigger (t0 = control step 2)
  const std::vector<double> expected = {
      0.6,                          // t=1 not damped
      c0,                           // t=2 damped, t - t0 = 0
      c0 * std::exp(-0.5),          // t=3
      c0 * std::exp(-1.0),          // t=4 (a low raw value does not matter while damped)
      c0 * std::exp(-1.5),          // t=5 damping ended: resumes from the decayed value
      c0 * std::exp(-1.0),          // t=6 ramp e^{mu (t - t1)}
      c0 * std::exp(-0.5),          // t=7
      c0,                           // t=8 ramp 0.8 < raw 0.9
      0.9,                          // t=9 ramp 1.32 >= raw: hand-over to the controller
      0.95,                         // t=10 free
  };
  for (size_t i = 0; i < rewards.size(); ++i) {
    const bool damped = damping.Update(rewards[i], static_cast<int64_t>(i), 100);
    EXPECT_EQ(damped, i >= 1 && i <= 3) << i;
    EXPECT_NEAR(damping.Confidence(raw[i]), expected[i], 1e-15) << "t=" << i + 1;
    if (i == 1) {
      EXPECT_DOUBLE_EQ(damping.start_confidence(), c0);
    }
    EXPECT_EQ(damping.recovering(), i >= 4 && i <= 7) << i;
  }
  // If the controller's own value falls under the ramp, it takes over at once.
  Damping drop(o);
  for (double r : {1.0, -1.0, -1.0}) {
    drop.Update(r, 0, 100);
    drop.Confidence(0.8);
  }
  drop.Update(1.0, 0, 100);
  EXPECT_DOUBLE_EQ(drop.Confidence(0.1), 0.1);
  EXPECT_FALSE(drop.recovering());
  EXPECT_DOUBLE_EQ(drop.Confidence(0.7), 0.7);
}

TEST(DampingTest, RoutingMovesTowardTheConservativeExpertWhileDamped) {
  DampingOptions o = EmaOnly();
  o.beta = 0.0;
  o.routing_rate = std::log(2.0);  // a = 1 - 2^-(t - t0): 0, 1/2, 3/4
  Damping damping(o);
  const at::Tensor w = at::tensor({0.2, 0.5, 0.3}, at::TensorOptions().dtype(at::kDouble));
  damping.Update(1.0, 0, 10);
  EXPECT_TRUE(at::equal(damping.Routing(w), w));
  damping.Update(-1.0, 1, 10);
  EXPECT_LT((damping.Routing(w) - w).abs().max().item<double>(), 1e-15);  // t = t0
  damping.Update(-1.0, 2, 10);
  const at::Tensor half = damping.Routing(w.view({1, 3}));
  EXPECT_EQ(half.sizes(), (at::IntArrayRef{1, 3}));
  EXPECT_NEAR(half[0][0].item<double>(), 0.6, 1e-15);
  EXPECT_NEAR(half[0][1].item<double>(), 0.25, 1e-15);
  EXPECT_NEAR(half[0][2].item<double>(), 0.15, 1e-15);
  damping.Update(-1.0, 3, 10);
  const at::Tensor three_quarters = damping.Routing(w);
  EXPECT_NEAR(three_quarters[0].item<double>(), 0.8, 1e-15);
  EXPECT_NEAR(three_quarters.sum().item<double>(), 1.0, 1e-15);
  damping.Update(1.0, 4, 10);
  EXPECT_TRUE(at::equal(damping.Routing(w), w));
}

TEST(DampingTest, StateRoundTripIsBitIdentical) {
  DampingOptions o;
  o.epsilon = 0.0;  // with rewards of |R| < 1.2 the default epsilon would damp almost always
  o.warmup_fraction = 0.1;
  o.variance_window = 5;
  o.delta = 0.5;
  // A reward sequence with irrational-looking values, damping episodes and recoveries.
  std::vector<double> rewards;
  for (int t = 0; t < 40; ++t) rewards.push_back(std::sin(0.7 * t) * (t % 3 ? 0.3 : 1.1) + 0.05);
  Damping first(o);
  for (int t = 0; t < 20; ++t) {
    first.Update(rewards[t], 10 * t, 400);
    first.Confidence(0.5 + 0.01 * t);
  }
  Damping resumed(o);
  resumed.LoadState(first.State());
  int damped_steps = 0;
  for (int t = 20; t < 40; ++t) {
    const bool a = first.Update(rewards[t], 10 * t, 400);
    const bool b = resumed.Update(rewards[t], 10 * t, 400);
    EXPECT_EQ(a, b) << t;
    damped_steps += a ? 1 : 0;
    const double ca = first.Confidence(0.3 + 0.02 * t);
    const double cb = resumed.Confidence(0.3 + 0.02 * t);
    EXPECT_EQ(std::memcmp(&ca, &cb, sizeof(double)), 0) << t;
    EXPECT_EQ(first.rbar(), resumed.rbar());
    EXPECT_EQ(first.variance(), resumed.variance());
  }
  // Measured: 6 of the 20 continued control steps are damped.
  EXPECT_GT(damped_steps, 0);   // the continuation exercises damping ...
  EXPECT_LT(damped_steps, 20);  // ... and its end
  for (const auto& [key, value] : first.State()) {
    EXPECT_TRUE(at::equal(value, resumed.State().at(key))) << key;
  }
}

TEST(DampingTest, LoadStateRejectsMismatchedState) {
  Damping damping;
  auto state = damping.State();
  state.erase("rbar");
  EXPECT_THROW(damping.LoadState(state), UserError);
  DampingOptions wider;
  wider.variance_window = 9;
  Damping other(wider);
  EXPECT_THROW(other.LoadState(Damping().State()), UserError);  // window of 8 vs 9
}

TEST(DampingTest, OptionChecks) {
  EXPECT_NO_THROW(DampingOptions().Check());
  DampingOptions o;
  o.beta = 1.0;
  EXPECT_THROW(o.Check(), UserError);
  o = DampingOptions();
  o.variance_window = 0;
  EXPECT_THROW(o.Check(), UserError);
  o = DampingOptions();
  o.warmup_fraction = -0.1;
  EXPECT_THROW(o.Check(), UserError);
  o = DampingOptions();
  o.decay_rate = -1;
  EXPECT_THROW(o.Check(), UserError);
  Damping damping;
  EXPECT_THROW(damping.Update(std::nan(""), 0, 10), UserError);
}

}  // namespace
}  // namespace wsnerf
