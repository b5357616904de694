#include "reports/html_assets.h"

// Defined in the sources that reports/CMakeLists.txt generates at build time: the bytes of each
// file and their count.
extern const char kWsnerfChartJs[];
extern const unsigned long kWsnerfChartJsSize;
extern const char kWsnerfReportCss[];
extern const unsigned long kWsnerfReportCssSize;
extern const char kWsnerfErrorCaptureJs[];
extern const unsigned long kWsnerfErrorCaptureJsSize;
extern const char kWsnerfReportJs[];
extern const unsigned long kWsnerfReportJsSize;

namespace wsnerf {

const std::string& ChartJsSource() {
  static const std::string kSource(kWsnerfChartJs, kWsnerfChartJsSize);
  return kSource;
}

const char* ChartJsVersion() { return "4.6.3"; }

const std::string& ReportCss() {
  static const std::string kSource(kWsnerfReportCss, kWsnerfReportCssSize);
  return kSource;
}

const std::string& ErrorCaptureScript() {
  static const std::string kSource(kWsnerfErrorCaptureJs, kWsnerfErrorCaptureJsSize);
  return kSource;
}

const std::string& ReportScript() {
  static const std::string kSource(kWsnerfReportJs, kWsnerfReportJsSize);
  return kSource;
}

}  // namespace wsnerf
