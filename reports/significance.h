#pragma once
// Paired significance test for table cells (issue 13, item 1): is a method's mean difference
// from a reference method (the column's best, or the full model in Table II) distinguishable
// from zero over the (scene, seed) pairs both ran?
//
// Two-sided paired sign-flip permutation test of mean(d) = 0: under the null each paired
// difference is as likely positive as negative, so the p-value is the share of sign patterns
// whose |mean| reaches the observed one. Exact (every one of the 2^n patterns) for n <= 16
// pairs, else `draws` random patterns from a fixed seed (deterministic tables). It assumes no
// distribution, which suits the 3-10 pairs a benchmark has; its smallest p-value is 2 / 2^n,
// so fewer than 6 pairs can never reach 5% (5 pairs: 2/32 = 0.0625).

#include <cstdint>
#include <vector>

namespace wsnerf {

struct PairedTestOptions {
  int max_exact_pairs = 16;      // enumerate all 2^n patterns up to this n
  int draws = 100000;            // random patterns beyond it
  uint64_t seed = 0x5eed2024;    // of the random patterns
  double alpha = 0.05;           // significance level the tables mark
  void Check() const;
};

struct PairedTestResult {
  int pairs = 0;
  double mean_difference = 0;  // mean of the differences as given
  double p_value = 1;          // 1 when there are no pairs
  bool exact = true;
};

PairedTestResult PairedSignFlipTest(const std::vector<double>& differences,
                                    const PairedTestOptions& options = {});

}  // namespace wsnerf
