#pragma once
// Tests only: the guide term of a ws-nerf run, alpha (1 - I_damp) C_t L_guide (SPEC 6 "Loss"),
// read back from its telemetry.jsonl. A control event at step k sets I_damp for steps k+1 on;
// a training line at step s reports its log window (previous line's step, s]. Every window whose
// steps are all undamped must show a guide term above 0, every window whose steps are all damped
// exactly 0: the damping acts where the telemetry says it does.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "core/json_config.h"

namespace wsnerf::testing {

struct GuideDampingTrace {
  int64_t damped_from = -1;  // step of the first control event with ctrl_damp = 1 (-1: none)
  int guided_windows = 0;    // log windows with the guide on
  int damped_windows = 0;    // log windows with the guide off
};

inline GuideDampingTrace CheckGuideFollowsDamping(const std::vector<Json>& telemetry) {
  std::vector<std::pair<int64_t, bool>> controls;  // (step, damped)
  for (const Json& line : telemetry) {
    if (line.value("event", "") != "control") continue;
    controls.emplace_back(line.at("step").get<int64_t>(), line.at("ctrl_damp").get<double>() == 1.0);
  }
  auto damped_at = [&](int64_t step) {
    bool damped = false;
    for (const auto& [k, d] : controls)
      if (k < step) damped = d;
    return damped;
  };
  GuideDampingTrace trace;
  for (const auto& [k, d] : controls) {
    if (d) {
      trace.damped_from = k;
      break;
    }
  }
  int64_t previous = 0;
  for (const Json& line : telemetry) {
    if (line.contains("event") || !line.contains("loss_guide")) continue;
    const int64_t step = line.at("step");
    bool all_on = true, all_off = true;
    for (int64_t t = previous + 1; t <= step; ++t) {
      (damped_at(t) ? all_on : all_off) = false;
    }
    const double guide = line.at("loss_guide");
    if (all_on) {
      EXPECT_GT(guide, 0.0) << "guide off at step " << step << " before damping";
      ++trace.guided_windows;
    }
    if (all_off) {
      EXPECT_EQ(guide, 0.0) << "guide on at step " << step << " while damped";
      ++trace.damped_windows;
    }
    previous = step;
  }
  EXPECT_GT(trace.guided_windows, 0) << "the guide was never on";
  return trace;
}

}  // namespace wsnerf::testing
