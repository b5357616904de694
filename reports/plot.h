#pragma once
// Plots of a run's telemetry.jsonl (SPEC section 6 "Telemetry") against step: one PNG with a
// panel per group of keys (confidence and damping, routing weights, reward, loss terms, probe
// PSNR, mask / gate / offset), drawn with PLplot's pngcairo driver. `wsnerf plot` calls
// PlotRunTelemetry.

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace wsnerf {

// One telemetry key against step. A null value (how JSON stores a NaN) is a NaN here and breaks
// the line instead of being dropped silently.
struct PlotSeries {
  std::string key;
  std::vector<double> steps;
  std::vector<double> values;
};

struct PlotPanel {
  std::string title;
  std::string y_label;
  // Values <= 0 cannot sit on a log axis: they break the line like a NaN.
  bool log_y = false;
  std::vector<PlotSeries> series;
};

struct PlotOptions {
  // Width of the whole image in pixels.
  int width = 1600;
  // Height of one row of panels in pixels.
  int row_height = 420;
  // Height of the band above the panels that holds the title.
  int title_height = 60;
  // Panels side by side (a single panel takes the whole width).
  int columns = 2;
  void Check() const;
};

// Reads telemetry for plotting (core/telemetry_file.h, strict), keyed by telemetry key. Every
// non-blank line must be a JSON object with a numeric "step"; otherwise FileError naming the path
// and the line number. Numbers and booleans are values, null is a NaN; strings (an event line's
// "event") and other types are not plottable and are left out.
std::map<std::string, PlotSeries> ReadTelemetrySeries(const std::string& path);

// The panels of the standard layout whose keys occur in `series` (a panel with none is left
// out; routing takes every ctrl_route_<k>, in order of k), or with `keys` non-empty one panel
// per key in that order. Requested keys that do not occur go to `missing` (may be null).
std::vector<PlotPanel> TelemetryPanels(const std::map<std::string, PlotSeries>& series,
                                       const std::vector<std::string>& keys,
                                       std::vector<std::string>* missing);

// (width, height) in pixels of a figure of `num_panels` panels.
std::pair<int, int> PlotImageSize(int num_panels, const PlotOptions& options);

// Draws `panels` (at least one) under `title` into a PNG at `path`, written atomically.
// UserError when PLplot's pngcairo driver is not installed. PLplot's state is process-wide: calls
// are serialised.
void WritePlotPng(const std::vector<PlotPanel>& panels, const std::string& title,
                  const std::string& path, const PlotOptions& options);

// "telemetry: <method> on <dataset>/<scene>, seed <k>" from run_dir/config.json when present
// (the folder's name otherwise). FileError when config.json exists but is malformed.
std::string RunPlotTitle(const std::string& run_dir);

struct RunPlotResult {
  std::string path;                  // the PNG written
  std::vector<std::string> panels;   // titles of the panels drawn
  std::vector<std::string> missing;  // requested keys that the file lacks
};

// run_dir/telemetry.jsonl -> out_path (default run_dir/telemetry.png). UserError when no
// requested or standard key occurs in the file.
RunPlotResult PlotRunTelemetry(const std::string& run_dir, const std::string& out_path,
                               const std::vector<std::string>& keys, const PlotOptions& options);

}  // namespace wsnerf
