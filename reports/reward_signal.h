#pragma once
// Is the controller's reward a signal? (issue 12, SPEC 6 "Reward".) The reward R_t is the change
// of a no-reference score Q of fixed probe views between two control steps. Over a run's
// telemetry this pairs every step that has both Q (the control event's ctrl_quality) and the
// trainer's probe PSNR against sharp GT, and compares their changes between consecutive such
// steps: a useful Q rises when the PSNR rises. Run with probe_every = control_every for one pair
// per control step; `wsnerf plot` prints the result when both keys occur.

#include <map>
#include <string>
#include <vector>

#include "reports/plot.h"

namespace wsnerf {

struct RewardSignal {
  std::vector<double> steps;           // steps with both values, ascending
  std::vector<double> quality_deltas;  // Q(s_i) - Q(s_{i-1})
  std::vector<double> psnr_deltas;     // PSNR(s_i) - PSNR(s_{i-1})
  int pairs() const { return static_cast<int>(quality_deltas.size()); }
  double correlation = 0;     // Pearson of the two deltas; NaN with < 3 pairs or no spread
  double sign_agreement = 0;  // fraction of pairs whose deltas have the same sign; NaN: no pairs
};

// series as ReadTelemetrySeries returns it; NaN values are skipped.
RewardSignal MeasureRewardSignal(const std::map<std::string, PlotSeries>& series,
                                 const std::string& quality_key = "ctrl_quality",
                                 const std::string& psnr_key = "probe_psnr");

}  // namespace wsnerf
