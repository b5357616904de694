#include "reports/plot.h"

#include <plplot.h>
#include <plstream.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <mutex>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/natural_sort.h"
#include "core/json_config.h"
#include "core/telemetry_file.h"
#include "reports/telemetry_panels.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

constexpr const char* kDevice = "pngcairo";
// Series with at most this many points also get a marker at each point: a sparse key (probe
// PSNR every few hundred steps) is otherwise a few unmarked kinks.
constexpr size_t kMarkerMaxPoints = 40;
// Character height relative to PLplot's default, which the cairo driver renders about 28
// pixels high (seen on our renders): 0.5 gives ~14-pixel labels.
constexpr double kTextScale = 0.5;
// Markers are a text glyph (U+25CF): at 0.28 about 6 pixels across, visible but not hiding the
// line's shape.
constexpr double kMarkerScale = 0.28;
// Panel margins in pixels: tick labels and the y label on the left, the x label below, the
// title above, the legend on the right (outside the data, so it never hides a curve).
constexpr int kMarginLeft = 110;
constexpr int kMarginBottom = 56;
constexpr int kMarginTop = 36;
// The legend strip is sized to the longest key: on our renders (the cairo driver's sans font at
// kTextScale) a label takes at most ~11 pixels per character after ~75 pixels of line sample
// and padding.
constexpr int kLegendMinWidth = 150;
constexpr int kLegendPadding = 75;
constexpr int kLegendPixelsPerChar = 11;
// Narrowest data area a panel keeps when a long key would widen the legend further.
constexpr int kMinDataWidth = 200;

// PLplot reads '#' as the start of an escape sequence (#u superscript, ...): double it.
std::string PlplotText(const std::string& text) {
  std::string out;
  for (char c : text) {
    out += c;
    if (c == '#') out += '#';
  }
  return out;
}

bool HasPngCairoDriver() {
  constexpr int kCapacity = 256;
  std::vector<const char*> menu(kCapacity), names(kCapacity);
  const char** menu_ptr = menu.data();
  const char** names_ptr = names.data();
  int count = kCapacity;
  plgFileDevs(&menu_ptr, &names_ptr, &count);
  for (int i = 0; i < count; ++i) {
    if (names[i] != nullptr && std::string(names[i]) == kDevice) return true;
  }
  return false;
}

// A panel's drawable points: finite, and positive on a log axis (there as log10).
bool Drawable(double value, bool log_y) { return std::isfinite(value) && (!log_y || value > 0); }
double AxisValue(double value, bool log_y) { return log_y ? std::log10(value) : value; }

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool Empty() const { return lo > hi; }
};

// Window for the y axis. Linear: 5% headroom; a constant series gets a band around it. Log:
// whole decades, so that PLplot's log axis always has labelled major ticks.
Range YWindow(const PlotPanel& panel) {
  Range r;
  for (const PlotSeries& s : panel.series) {
    for (double v : s.values) {
      if (Drawable(v, panel.log_y)) r.Add(AxisValue(v, panel.log_y));
    }
  }
  if (r.Empty()) return Range{0.0, 1.0};
  if (panel.log_y) {
    Range d{std::floor(r.lo), std::ceil(r.hi)};
    if (d.hi <= d.lo) d.hi = d.lo + 1;
    return d;
  }
  double span = r.hi - r.lo;
  if (span <= 1e-12 * std::max(1.0, std::abs(r.hi))) {
    span = std::max(std::abs(r.hi) * 0.1, 1e-3);
    return Range{r.lo - span, r.hi + span};
  }
  return Range{r.lo - 0.05 * span, r.hi + 0.05 * span};
}

// cmap0: 0 background, 1 axes and text, 2 grid, then the series colours (matplotlib's tab10,
// distinguishable and colour-blind tolerable).
constexpr int kAxisColor = 1;
constexpr int kGridColor = 2;
constexpr int kFirstSeriesColor = 3;
constexpr int kSeriesColors = 10;
void SetPalette(plstream& pls) {
  const PLINT r[] = {255, 0, 215, 31, 255, 44, 214, 148, 140, 227, 127, 188, 23};
  const PLINT g[] = {255, 0, 215, 119, 127, 160, 39, 103, 86, 119, 127, 189, 190};
  const PLINT b[] = {255, 0, 215, 180, 14, 44, 40, 189, 75, 194, 127, 34, 207};
  pls.scmap0(r, g, b, kFirstSeriesColor + kSeriesColors);
}

void DrawSeries(plstream& pls, const PlotSeries& s, bool log_y, int color, int style) {
  pls.col0(color);
  pls.lsty(style);
  pls.width(2.0);
  std::vector<PLFLT> xs, ys;
  size_t points = 0;
  for (double v : s.values) points += Drawable(v, log_y) ? 1 : 0;
  const bool markers = points <= kMarkerMaxPoints;
  auto flush = [&] {
    if (xs.size() >= 2) pls.line(static_cast<PLINT>(xs.size()), xs.data(), ys.data());
    // A lone point between gaps has no line: it needs a marker to be seen at all.
    if (markers || xs.size() == 1) {
      pls.lsty(1);
      pls.schr(0, kMarkerScale);
      pls.string(static_cast<PLINT>(xs.size()), xs.data(), ys.data(), "●");
      pls.schr(0, kTextScale);
      pls.lsty(style);
    }
    xs.clear();
    ys.clear();
  };
  for (size_t i = 0; i < s.values.size(); ++i) {
    if (!Drawable(s.values[i], log_y)) {
      flush();
      continue;
    }
    xs.push_back(s.steps[i]);
    ys.push_back(AxisValue(s.values[i], log_y));
  }
  flush();
  pls.lsty(1);
}

void DrawLegend(plstream& pls, const PlotPanel& panel) {
  const int n = static_cast<int>(panel.series.size());
  std::vector<PLINT> opts(n, PL_LEGEND_LINE), text_colors(n, kAxisColor), colors(n), styles(n);
  std::vector<PLFLT> widths(n, 2.0);
  std::vector<std::string> labels(n);
  std::vector<const char*> texts(n);
  for (int i = 0; i < n; ++i) {
    colors[i] = kFirstSeriesColor + i % kSeriesColors;
    styles[i] = 1 + (i / kSeriesColors) % 8;
    labels[i] = PlplotText(panel.series[i].key);
    texts[i] = labels[i].c_str();
  }
  PLFLT legend_width = 0, legend_height = 0;
  // Placed inside the current viewport (the legend strip): PLplot's outside positions are
  // centred or diagonal to the data viewport, never top-aligned beside it.
  pls.legend(&legend_width, &legend_height, PL_LEGEND_BACKGROUND,
             PL_POSITION_LEFT | PL_POSITION_TOP | PL_POSITION_INSIDE, 0.0, 0.0, 0.18,
             /*bg_color=*/0, /*bb_color=*/kAxisColor, /*bb_style=*/1, /*nrow=*/0, /*ncolumn=*/0, n,
             opts.data(), /*text_offset=*/0.6, /*text_scale=*/kTextScale, /*text_spacing=*/2.4,
             /*text_justification=*/0.0, text_colors.data(), texts.data(), nullptr, nullptr,
             nullptr, nullptr, colors.data(), styles.data(), widths.data(), nullptr, nullptr,
             nullptr, nullptr);
}

struct PixelBox {
  double x0, x1, y0, y1;  // normalized device coordinates of the panel's cell
};

// One width for every panel of a figure, so that the data areas line up.
int LegendWidth(const std::vector<PlotPanel>& panels, int cell_width) {
  size_t longest = 0;
  for (const PlotPanel& panel : panels) {
    for (const PlotSeries& s : panel.series) longest = std::max(longest, s.key.size());
  }
  const int wanted = std::max(kLegendMinWidth,
                              kLegendPadding + kLegendPixelsPerChar * static_cast<int>(longest));
  return std::min(wanted, cell_width - kMarginLeft - kMinDataWidth);
}

void DrawPanel(plstream& pls, const PlotPanel& panel, const PixelBox& cell, const Range& x,
               int legend_width, int width, int height) {
  const double mx0 = static_cast<double>(kMarginLeft) / width;
  const double mx1 = static_cast<double>(legend_width) / width;
  const double my0 = static_cast<double>(kMarginBottom) / height;
  const double my1 = static_cast<double>(kMarginTop) / height;
  pls.vpor(cell.x0 + mx0, cell.x1 - mx1, cell.y0 + my0, cell.y1 - my1);
  const Range y = YWindow(panel);
  pls.wind(x.lo, x.hi, y.lo, y.hi);
  const std::string log = panel.log_y ? "l" : "";
  pls.width(1.0);
  pls.col0(kGridColor);
  pls.box("g", 0, 0, ("g" + log).c_str(), 0, 0);
  pls.col0(kAxisColor);
  pls.box("bcnst", 0, 0, ("bcnstv" + log).c_str(), 0, 0);
  pls.mtex("b", 3.0, 0.5, 0.5, "step");
  // Log tick labels (10^-2) are wider than linear ones.
  pls.mtex("l", panel.log_y ? 7.0 : 6.2, 0.5, 0.5, PlplotText(panel.y_label).c_str());
  pls.schr(0, 1.2 * kTextScale);
  pls.mtex("t", 0.9, 0.5, 0.5, PlplotText(panel.title).c_str());
  pls.schr(0, kTextScale);
  bool any = false;
  for (size_t i = 0; i < panel.series.size(); ++i) {
    const PlotSeries& s = panel.series[i];
    for (double v : s.values) any = any || Drawable(v, panel.log_y);
    DrawSeries(pls, s, panel.log_y, kFirstSeriesColor + static_cast<int>(i) % kSeriesColors,
               1 + static_cast<int>(i / kSeriesColors) % 8);
  }
  pls.col0(kAxisColor);
  if (!any) {
    pls.ptex(0.5 * (x.lo + x.hi), 0.5 * (y.lo + y.hi), 1, 0, 0.5,
             panel.log_y ? "no positive finite values" : "no finite values");
  }
  const double legend_gap = 12.0 / width;
  pls.vpor(cell.x1 - mx1 + legend_gap, cell.x1 - legend_gap / 2, cell.y0 + my0, cell.y1 - my1);
  DrawLegend(pls, panel);
}

std::mutex& PlplotMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

void PlotOptions::Check() const {
  WSNERF_USER_CHECK(width >= 400 && width <= 20000, "plot: width must be in [400, 20000], got ",
                    width);
  WSNERF_USER_CHECK(row_height >= 150 && row_height <= 10000,
                    "plot: row_height must be in [150, 10000], got ", row_height);
  WSNERF_USER_CHECK(title_height >= 0 && title_height <= 1000,
                    "plot: title_height must be in [0, 1000], got ", title_height);
  WSNERF_USER_CHECK(columns >= 1 && columns <= 8, "plot: columns must be in [1, 8], got ",
                    columns);
  WSNERF_USER_CHECK(width / columns >= kMarginLeft + kLegendMinWidth + kMinDataWidth,
                    "plot: width ", width,
                    " leaves too little room for ", columns, " columns of panels");
}

std::map<std::string, PlotSeries> ReadTelemetrySeries(const std::string& path) {
  std::map<std::string, PlotSeries> series;
  for (auto& [key, s] : TelemetrySeriesOf(ReadTelemetryFile(path).records))
    series[key] = PlotSeries{key, std::move(s.steps), std::move(s.values)};
  return series;
}

std::vector<PlotPanel> TelemetryPanels(const std::map<std::string, PlotSeries>& series,
                                       const std::vector<std::string>& keys,
                                       std::vector<std::string>* missing) {
  std::vector<PlotPanel> panels;
  if (!keys.empty()) {
    // A key of the standard layout keeps its axis (log for losses, dB for PSNR) on its own.
    std::map<std::string, const TelemetryPanelSpec*> spec_of;
    for (const TelemetryPanelSpec& spec : StandardTelemetryPanels()) {
      for (const std::string& key : spec.keys) spec_of[key] = &spec;
    }
    for (const std::string& key : keys) {
      const auto it = series.find(key);
      if (it == series.end()) {
        if (missing != nullptr) missing->push_back(key);
        continue;
      }
      const auto spec = spec_of.find(key);
      if (spec == spec_of.end()) {
        panels.push_back(PlotPanel{key, "value", false, {it->second}});
      } else {
        panels.push_back(
            PlotPanel{key, spec->second->y_label, spec->second->log_y, {it->second}});
      }
    }
    return panels;
  }
  for (const TelemetryPanelSpec& spec : StandardTelemetryPanels()) {
    PlotPanel panel{spec.title, spec.y_label, spec.log_y, {}};
    for (const std::string& key : spec.keys) {
      const auto it = series.find(key);
      if (it != series.end()) panel.series.push_back(it->second);
    }
    const std::string prefix = spec.prefix;
    if (!prefix.empty()) {
      std::vector<const PlotSeries*> matched;
      for (auto it = series.lower_bound(prefix);
           it != series.end() && it->first.compare(0, prefix.size(), prefix) == 0; ++it) {
        matched.push_back(&it->second);
      }
      std::sort(matched.begin(), matched.end(), [&](const PlotSeries* a, const PlotSeries* b) {
        return NaturalLess(a->key, b->key);  // ctrl_route_2 before ctrl_route_10
      });
      for (const PlotSeries* s : matched) panel.series.push_back(*s);
    }
    if (!panel.series.empty()) panels.push_back(std::move(panel));
  }
  return panels;
}

std::pair<int, int> PlotImageSize(int num_panels, const PlotOptions& options) {
  WSNERF_CHECK(num_panels >= 1, "a plot needs at least one panel");
  const int columns = std::min(options.columns, num_panels);
  const int rows = (num_panels + columns - 1) / columns;
  return {options.width, options.title_height + rows * options.row_height};
}

void WritePlotPng(const std::vector<PlotPanel>& panels, const std::string& title,
                  const std::string& path, const PlotOptions& options) {
  options.Check();
  WSNERF_CHECK(!panels.empty(), "a plot needs at least one panel");
  // Named copies, not a structured binding: the lambda below uses them, and clang before 16
  // refuses to capture structured bindings (the fuzz build uses clang 14).
  const std::pair<int, int> size = PlotImageSize(static_cast<int>(panels.size()), options);
  const int width = size.first;
  const int height = size.second;
  const int columns = std::min(options.columns, static_cast<int>(panels.size()));
  std::lock_guard<std::mutex> lock(PlplotMutex());
  // PLplot calls exit() when plinit cannot find its device: ask for the driver first.
  WSNERF_USER_CHECK(HasPngCairoDriver(), "plot: PLplot's '", kDevice,
                    "' driver is not installed (Debian package plplot-driver-cairo)");
  Range x;
  for (const PlotPanel& panel : panels) {
    for (const PlotSeries& s : panel.series) {
      for (size_t i = 0; i < s.steps.size(); ++i) {
        if (Drawable(s.values[i], panel.log_y)) x.Add(s.steps[i]);
      }
    }
  }
  if (x.Empty()) x = Range{0, 1};
  if (x.hi <= x.lo) x = Range{x.lo - 1, x.hi + 1};

  const int legend_width = LegendWidth(panels, width / columns);

  WriteFileAtomicWith(path, [&](const std::string& temp) {
    // PLplot also exits when it cannot open its output: open it here first, where a failure is
    // an error that names the file.
    FILE* probe = std::fopen(temp.c_str(), "wb");
    WSNERF_FILE_CHECK(probe != nullptr, temp, "cannot open for writing");
    std::fclose(probe);
    {
      plstream pls;  // a stream of its own, ended by the destructor (which writes the file)
      pls.sdev(kDevice);
      pls.sfnam(temp.c_str());
      pls.spage(0, 0, width, height, 0, 0);  // pngcairo ignores the resolution (measured)
      SetPalette(pls);
      pls.init();
      pls.adv(0);
      pls.col0(kAxisColor);
      pls.schr(0, kTextScale);
      pls.ssym(0, kTextScale);
      // Steps as plain integers up to 7 digits, not 1.5 (x10^4).
      pls.sxax(7, 0);
      if (options.title_height > 0) {
        pls.vpor(0.0, 1.0, 1.0 - static_cast<double>(options.title_height) / height, 1.0);
        pls.wind(0, 1, 0, 1);
        pls.schr(0, 1.6 * kTextScale);
        pls.ptex(0.5, 0.45, 1, 0, 0.5, PlplotText(title).c_str());
        pls.schr(0, kTextScale);
      }
      for (size_t i = 0; i < panels.size(); ++i) {
        const int row = static_cast<int>(i) / columns, column = static_cast<int>(i) % columns;
        const double top = 1.0 - static_cast<double>(options.title_height +
                                                     row * options.row_height) / height;
        const PixelBox cell{static_cast<double>(column) / columns,
                            static_cast<double>(column + 1) / columns,
                            top - static_cast<double>(options.row_height) / height, top};
        DrawPanel(pls, panels[i], cell, x, legend_width, width, height);
      }
    }
    std::error_code ec;
    WSNERF_FILE_CHECK(fs::file_size(temp, ec) > 0 && !ec, temp, "PLplot wrote no image");
  });
}

std::string RunPlotTitle(const std::string& run_dir) {
  const fs::path config_path = fs::path(run_dir) / "config.json";
  std::string name = fs::path(run_dir).lexically_normal().filename().string();
  if (name.empty()) name = fs::path(run_dir).lexically_normal().parent_path().filename().string();
  if (!fs::exists(config_path)) return "telemetry: " + name;
  const Json config = ReadJsonFile(config_path.string());
  WSNERF_FILE_CHECK(config.is_object(), config_path.string(), "is not a JSON object");
  auto text = [&](const char* key) -> std::string {
    const auto it = config.find(key);
    if (it == config.end() || it->is_null()) return "";
    return it->is_string() ? it->get<std::string>() : it->dump();
  };
  const std::string method = text("method"), dataset = text("dataset"), scene = text("scene"),
                    seed = text("seed");
  std::string title = "telemetry: " + (method.empty() ? name : method);
  if (!scene.empty()) title += " on " + (dataset.empty() ? scene : dataset + "/" + scene);
  if (!seed.empty()) title += ", seed " + seed;
  return title;
}

RunPlotResult PlotRunTelemetry(const std::string& run_dir, const std::string& out_path,
                               const std::vector<std::string>& keys, const PlotOptions& options) {
  options.Check();
  const std::string telemetry = (fs::path(run_dir) / "telemetry.jsonl").string();
  WSNERF_FILE_CHECK(fs::is_directory(run_dir), run_dir, "not a folder");
  WSNERF_FILE_CHECK(fs::exists(telemetry), telemetry, "no telemetry (has the run trained?)");
  const std::map<std::string, PlotSeries> series = ReadTelemetrySeries(telemetry);
  RunPlotResult result;
  result.path = out_path.empty() ? (fs::path(run_dir) / "telemetry.png").string() : out_path;
  WSNERF_USER_CHECK(fs::path(result.path).extension() == ".png", "plot: output '", result.path,
                    "' must end in .png");
  const std::vector<PlotPanel> panels = TelemetryPanels(series, keys, &result.missing);
  if (panels.empty()) {
    std::string present;
    for (const auto& [key, s] : series) present += (present.empty() ? "" : ", ") + key;
    throw FileError(telemetry, std::string(keys.empty() ? "none of the standard panels' keys"
                                                        : "none of the requested keys") +
                                   " occurs; plottable keys: " +
                                   (present.empty() ? "(none)" : present));
  }
  WritePlotPng(panels, RunPlotTitle(run_dir), result.path, options);
  for (const PlotPanel& panel : panels) result.panels.push_back(panel.title);
  return result;
}

}  // namespace wsnerf
