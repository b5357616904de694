#include "reports/significance.h"

#include <cmath>
#include <random>

#include "core/error.h"

namespace wsnerf {

void PairedTestOptions::Check() const {
  WSNERF_USER_CHECK(max_exact_pairs >= 0 && max_exact_pairs <= 24,
                    "paired test: max_exact_pairs must be in [0, 24]");
  WSNERF_USER_CHECK(draws >= 1, "paired test: draws must be >= 1");
  WSNERF_USER_CHECK(alpha > 0 && alpha < 1, "paired test: alpha must be in (0, 1)");
}

PairedTestResult PairedSignFlipTest(const std::vector<double>& d, const PairedTestOptions& options) {
  options.Check();
  PairedTestResult result;
  result.pairs = static_cast<int>(d.size());
  if (d.empty()) return result;
  double sum = 0, scale = 0;
  for (double v : d) {
    sum += v;
    scale += std::abs(v);
  }
  result.mean_difference = sum / static_cast<double>(d.size());
  // Patterns whose |sum| equals the observed one count as reaching it; the tolerance keeps
  // rounding in the summation order from splitting such ties.
  const double observed = std::abs(sum) - 1e-12 * std::max(scale, 1e-300);
  const int n = result.pairs;
  if (n <= options.max_exact_pairs) {
    const uint64_t patterns = uint64_t{1} << n;
    uint64_t reach = 0;
    for (uint64_t mask = 0; mask < patterns; ++mask) {
      double s = 0;
      for (int i = 0; i < n; ++i) s += (mask >> i & 1) ? -d[i] : d[i];
      reach += std::abs(s) >= observed;
    }
    result.p_value = static_cast<double>(reach) / static_cast<double>(patterns);
    result.exact = true;
    return result;
  }
  std::mt19937_64 rng(options.seed);
  uint64_t reach = 0;
  for (int k = 0; k < options.draws; ++k) {
    double s = 0;
    for (int i = 0; i < n; ++i) s += (rng() & 1) ? -d[i] : d[i];
    reach += std::abs(s) >= observed;
  }
  // The observed pattern counts once more (a valid p-value for a random subset of patterns).
  result.p_value = static_cast<double>(reach + 1) / static_cast<double>(options.draws + 1);
  result.exact = false;
  return result;
}

}  // namespace wsnerf
