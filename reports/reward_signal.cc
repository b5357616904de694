#include "reports/reward_signal.h"

#include <cmath>
#include <limits>

namespace wsnerf {
namespace {

std::map<double, double> FiniteByStep(const PlotSeries& s) {
  std::map<double, double> out;
  for (size_t i = 0; i < s.steps.size() && i < s.values.size(); ++i) {
    if (std::isfinite(s.values[i])) out[s.steps[i]] = s.values[i];
  }
  return out;
}

double Pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const size_t n = a.size();
  if (n < 3) return nan;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= n;
  mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  if (saa <= 0 || sbb <= 0) return nan;
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

RewardSignal MeasureRewardSignal(const std::map<std::string, PlotSeries>& series,
                                 const std::string& quality_key, const std::string& psnr_key) {
  RewardSignal r;
  r.correlation = r.sign_agreement = std::numeric_limits<double>::quiet_NaN();
  const auto q = series.find(quality_key);
  const auto p = series.find(psnr_key);
  if (q == series.end() || p == series.end()) return r;
  const std::map<double, double> quality = FiniteByStep(q->second);
  const std::map<double, double> psnr = FiniteByStep(p->second);
  std::vector<std::pair<double, double>> both;
  for (const auto& [step, value] : quality) {
    const auto it = psnr.find(step);
    if (it == psnr.end()) continue;
    r.steps.push_back(step);
    both.emplace_back(value, it->second);
  }
  int agree = 0;
  for (size_t i = 1; i < both.size(); ++i) {
    const double dq = both[i].first - both[i - 1].first;
    const double dp = both[i].second - both[i - 1].second;
    r.quality_deltas.push_back(dq);
    r.psnr_deltas.push_back(dp);
    if ((dq > 0 && dp > 0) || (dq < 0 && dp < 0) || (dq == 0 && dp == 0)) ++agree;
  }
  if (r.pairs() > 0) r.sign_agreement = static_cast<double>(agree) / r.pairs();
  r.correlation = Pearson(r.quality_deltas, r.psnr_deltas);
  return r;
}

}  // namespace wsnerf
