#pragma once
// Which telemetry keys are drawn together, and on what axis (SPEC section 6 "Telemetry", grouped
// by what is read together): the one list behind `wsnerf plot`'s panels (reports/plot.h) and
// the HTML report's controller charts (reports/html_charts.h).

#include <string>
#include <vector>

namespace wsnerf {

struct TelemetryPanelSpec {
  const char* title;
  const char* y_label;
  bool log_y;
  std::vector<std::string> keys;
  const char* prefix;  // every key with this prefix, after `keys` ("" = none)
  // Every key is the controller's (ctrl_*): the HTML report draws such panels per method in its
  // controller section (losses and probe PSNR are its per-scene training curves instead).
  bool controller;
};

inline const std::vector<TelemetryPanelSpec>& StandardTelemetryPanels() {
  static const std::vector<TelemetryPanelSpec> kPanels = {
      {"confidence and damping", "value", false, {"ctrl_confidence", "ctrl_damp"}, "", true},
      {"routing weights", "weight", false, {}, "ctrl_route_", true},
      {"reward", "value", false, {"ctrl_reward", "ctrl_reward_ema", "ctrl_reward_var"}, "", true},
      {"loss terms", "loss (log scale)", true,
       {"loss_recon", "loss_guide", "loss_reg", "ctrl_loss", "loss"}, "", false},
      {"probe PSNR", "PSNR (dB)", false, {"probe_psnr"}, "", false},
      {"mask / gate / offset", "value", false,
       {"ctrl_mask_mean", "ctrl_gate_mean", "ctrl_offset"}, "", true},
  };
  return kPanels;
}

}  // namespace wsnerf
