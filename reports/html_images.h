#pragma once
// The HTML report's grid of test views, its images inlined as base64 data: URIs (the page opens
// offline and alone).

#include <string>
#include <vector>

#include "reports/html_report.h"
#include "reports/result_store.h"

namespace wsnerf::html {

// Per scene: rows = test views (the first options.max_views_per_scene); columns = the sharp
// ground truth, the blurry training view nearest to it in capture order, each method's render
// (its lowest seed). Views come from results.json's scene_dir, else from the first run's
// renders. A scene folder that cannot be read, and images that are missing, not a web format or
// over options.max_image_bytes, are named in the grid or in `notes`; `images` counts the images
// inlined.
std::string ViewGridHtml(const std::vector<RunRecord>& records, const HtmlReportOptions& options,
                         std::vector<std::string>* notes, int* images);

}  // namespace wsnerf::html
