#include "engine/field/sample_pruning.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/error.h"
#include "engine/field/compositing.h"

namespace wsnerf {
namespace {

PackedSamples MakeSamples(const std::vector<int64_t>& counts, float step) {
  std::vector<int64_t> idx, off = {0};
  std::vector<float> t;
  for (size_t r = 0; r < counts.size(); ++r) {
    for (int64_t i = 0; i < counts[r]; ++i) {
      idx.push_back(int64_t(r));
      t.push_back(1.0f + step * (float(i) + 0.5f));
    }
    off.push_back(off.back() + counts[r]);
  }
  PackedSamples s;
  s.ray_indices = at::tensor(idx, at::kLong);
  s.ray_offsets = at::tensor(off, at::kLong);
  s.t = at::tensor(t, at::kFloat);
  s.dt = at::full({int64_t(idx.size())}, step, at::kFloat);
  return s;
}

TEST(SamplePruning, StopsBehindAnOpaqueSample) {
  // One ray: empty, empty, opaque wall (tau = 20), then samples behind it.
  PackedSamples s = MakeSamples({6}, 0.1f);
  at::Tensor sigma = at::tensor({0.0f, 0.0f, 200.0f, 5.0f, 5.0f, 5.0f});
  PruneOptions options;
  at::Tensor keep = ContributingSamples(sigma, s.dt, s.ray_offsets, options);
  EXPECT_TRUE(at::equal(keep.to(at::kLong), at::tensor({1, 1, 1, 0, 0, 0}, at::kLong)));
  options.alpha_threshold = 0.01;
  keep = ContributingSamples(sigma, s.dt, s.ray_offsets, options);
  EXPECT_TRUE(at::equal(keep.to(at::kLong), at::tensor({0, 0, 1, 0, 0, 0}, at::kLong)));
}

TEST(SamplePruning, FusedMatchesReference) {
  at::manual_seed(3);
  std::vector<int64_t> counts;
  for (int r = 0; r < 500; ++r) counts.push_back((r * 7) % 40);
  PackedSamples s = MakeSamples(counts, 0.05f);
  at::Tensor sigma = at::rand({s.NumSamples()}) * at::rand({s.NumSamples()}).gt(0.7) * 40;
  for (double eps : {1e-4, 1e-2}) {
    for (double alpha : {0.0, 1e-2}) {
      PruneOptions options{eps, alpha};
      at::Tensor fused = ContributingSamples(sigma, s.dt, s.ray_offsets, options);
      at::Tensor ref =
          ContributingSamplesReference(sigma, s.dt, s.ray_indices, s.ray_offsets, options);
      EXPECT_TRUE(at::equal(fused, ref)) << "eps " << eps << " alpha " << alpha;
      EXPECT_LT(fused.sum().item<int64_t>(), s.NumSamples());  // the rule does prune
    }
  }
}

TEST(SamplePruning, PrunedCompositeMatchesFullComposite) {
  // Dropping samples behind T < eps changes the rendered colour by at most ~eps.
  at::manual_seed(4);
  std::vector<int64_t> counts(300, 48);
  PackedSamples s = MakeSamples(counts, 0.05f);
  at::Tensor sigma = at::rand({s.NumSamples()}) * 60;
  at::Tensor rgb = at::rand({s.NumSamples(), 3});
  PruneOptions options;
  at::Tensor keep = ContributingSamples(sigma, s.dt, s.ray_offsets, options);
  PackedSamples kept = SelectSamples(s, keep);
  ASSERT_LT(kept.NumSamples(), s.NumSamples() / 2);
  EXPECT_TRUE(at::equal(kept.ray_offsets.slice(0, 1) - kept.ray_offsets.slice(0, 0, -1),
                        at::bincount(kept.ray_indices, {}, 300)));
  const at::Tensor index = at::nonzero(keep).squeeze(1);
  CompositeOutput full = Composite(sigma, rgb, s.t, s.dt, s.ray_offsets);
  CompositeOutput pruned = Composite(sigma.index_select(0, index), rgb.index_select(0, index),
                                     kept.t, kept.dt, kept.ray_offsets);
  EXPECT_LT((full.rgb - pruned.rgb).abs().max().item<double>(), 2e-4);
}

TEST(SamplePruning, EmptyRaysAndBadOptions) {
  PackedSamples s = MakeSamples({0, 3, 0}, 0.1f);
  at::Tensor keep = ContributingSamples(at::zeros({3}), s.dt, s.ray_offsets, PruneOptions{});
  PackedSamples kept = SelectSamples(s, keep);
  EXPECT_TRUE(at::equal(kept.ray_offsets, s.ray_offsets));
  PackedSamples none = SelectSamples(s, at::zeros({3}, at::kBool));
  EXPECT_EQ(none.NumSamples(), 0);
  EXPECT_EQ(none.ray_offsets.size(0), 4);
  EXPECT_THROW(PruneOptions({1.5, 0}).Check(), UserError);
  EXPECT_THROW(PruneOptions({0, -1}).Check(), UserError);
  EXPECT_THROW(PruneOptions({1e-4, 0, 0}).Check(), UserError);
  EXPECT_THROW(PruneOptions({1e-4, 0, 16, 1.5}).Check(), UserError);
}

TEST(SamplePruning, ScheduleSkipsThePassWhileItSavesLittle) {
  PruneOptions options;
  options.check_every = 4;
  options.min_saving = 0.1;
  PruneSchedule schedule(options);
  EXPECT_TRUE(schedule.ShouldPrune(1));  // until the first check says otherwise
  schedule.Record(1, 100, 99);           // not a check step: ignored
  EXPECT_TRUE(schedule.ShouldPrune(2));
  schedule.Record(4, 100, 95);           // removed 5% < 10%
  EXPECT_FALSE(schedule.ShouldPrune(5));
  EXPECT_FALSE(schedule.ShouldPrune(7));
  EXPECT_FALSE(schedule.OptionsAt(7).Enabled());
  EXPECT_EQ(schedule.OptionsAt(8).early_stop_eps, options.early_stop_eps);
  EXPECT_TRUE(schedule.ShouldPrune(8));  // re-tried at every check step
  schedule.Record(8, 100, 60);
  EXPECT_TRUE(schedule.ShouldPrune(9));
  EXPECT_TRUE(schedule.active());
  EXPECT_FALSE(PruneSchedule(PruneOptions{0, 0}).ShouldPrune(0));  // pruning off
}

}  // namespace
}  // namespace wsnerf
