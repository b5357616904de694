#include <cstdio>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "reports/plot.h"
#include "reports/reward_signal.h"

namespace wsnerf {

int RunPlotCommand(int argc, char** argv) {
  CLI::App app(
      "Plot a run's telemetry.jsonl against step into a PNG: confidence and damping, routing "
      "weights, reward, loss terms (log y), probe PSNR, mask / gate / offset (panels whose keys "
      "the file lacks are left out)",
      argv[0]);
  std::string run, out;
  std::vector<std::string> keys;
  PlotOptions options;
  app.add_option("--run", run,
                 "Run directory holding telemetry.jsonl (its config.json gives the title)")
      ->required();
  app.add_option("--out", out, "Output PNG (default: <run>/telemetry.png)");
  app.add_option("--keys", keys,
                 "Comma-separated telemetry keys, one panel each, instead of the standard panels")
      ->delimiter(',');
  app.add_option("--width", options.width, "Image width in pixels")->capture_default_str();
  app.add_option("--row-height", options.row_height, "Height of a row of panels in pixels")
      ->capture_default_str();
  app.add_option("--columns", options.columns, "Panels side by side")->capture_default_str();
  return ParseAndRun(app, argc, argv, [&] {
    const RunPlotResult result = PlotRunTelemetry(run, out, keys, options);
    for (const std::string& key : result.missing) {
      std::fprintf(stderr, "plot: key '%s' is not in the telemetry: skipped\n", key.c_str());
    }
    std::string panels;
    for (const std::string& panel : result.panels) panels += (panels.empty() ? "" : ", ") + panel;
    std::printf("wrote %s: %zu panel(s): %s\n", result.path.c_str(), result.panels.size(),
                panels.c_str());
    const RewardSignal signal = MeasureRewardSignal(ReadTelemetrySeries(run + "/telemetry.jsonl"));
    if (signal.pairs() > 0) {
      std::printf("reward signal: %d pairs of consecutive steps with ctrl_quality and probe_psnr: "
                  "correlation of their changes %.3f, same sign %.0f%%\n",
                  signal.pairs(), signal.correlation, 100 * signal.sign_agreement);
    }
    return kExitOk;
  });
}

}  // namespace wsnerf
