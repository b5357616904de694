#pragma once
// The report page's static text, compiled into the binary at build time (reports/CMakeLists.txt
// runs reports/vendor/embed_file.cmake on each file) so that report.html inlines it and opens
// offline: the vendored Chart.js, and the page's own script and style sheet (reports/html/).

#include <string>

namespace wsnerf {

// The vendored Chart.js UMD build (reports/vendor/chartjs/) compiled into the binary, and its
// version.
const std::string& ChartJsSource();
const char* ChartJsVersion();

// reports/html/report.css: the page's style sheet.
const std::string& ReportCss();
// reports/html/error_capture.js: the first script of the page. Errors (uncaught, or through
// console.error) are written into #report-errors, so that a test reading the DOM sees them.
const std::string& ErrorCaptureScript();
// reports/html/report.js: the last script of the page; draws every chart from the data inlined
// in <script id="report-data"> (reports/html_charts.h).
const std::string& ReportScript();

}  // namespace wsnerf
