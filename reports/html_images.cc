#include "reports/html_images.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/atomic_file.h"
#include "datasets/scene_io.h"
#include "reports/html_escape.h"
#include "reports/html_runs.h"

namespace wsnerf::html {
namespace fs = std::filesystem;
namespace {

std::string MimeType(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  return "";
}

std::string FindImage(const fs::path& folder, const std::string& stem) {
  std::error_code ec;
  for (const char* ext : {".png", ".jpg", ".jpeg", ".webp", ".exr"}) {
    const fs::path p = folder / (stem + ext);
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

// A grid cell: the image inlined, or why not.
std::string FigureHtml(const std::string& path, const std::string& caption,
                       const HtmlReportOptions& options, int* images) {
  std::string body;
  std::error_code ec;
  if (path.empty()) {
    body = "<div class=\"noimg\">none</div>";
  } else if (!fs::is_regular_file(path, ec)) {
    body = "<div class=\"noimg\">missing: " + HtmlEscape(path) + "</div>";
  } else if (MimeType(path).empty()) {
    body =
        "<div class=\"noimg\">not a web image: " + HtmlEscape(fs::path(path).filename().string()) +
        "</div>";
  } else if (fs::file_size(path, ec) > options.max_image_bytes) {
    body = "<div class=\"noimg\">too large to inline: " + HtmlEscape(path) + "</div>";
  } else {
    body = "<img alt=\"" + HtmlEscape(caption) + "\" title=\"" + HtmlEscape(path) +
           "\" src=\"data:" + MimeType(path) + ";base64," + Base64Encode(ReadFileToString(path)) +
           "\">";
    ++*images;
  }
  return "<figure>" + body + "<figcaption>" + HtmlEscape(caption) + "</figcaption></figure>";
}

// A scene's grid rows: each test view with its ground truth and its nearest blurry training
// view ("" where there is none).
struct SceneViews {
  std::vector<std::string> names, gt, blurry, blurry_names;
  size_t size() const { return names.size(); }
};

// The test views of the scene folder. May throw on an unreadable folder, leaving `views` as
// far as it got.
void AddViewsOfScene(const std::string& scene_dir, const HtmlReportOptions& options,
                     SceneViews* views) {
  SceneReadOptions read;
  read.check_images = false;
  read.require_poses = false;
  const Scene scene = ReadScene(scene_dir, read);
  const std::vector<int> train = scene.TrainIndices();
  for (int i : scene.TestIndices()) {
    if (static_cast<int>(views->size()) >= options.max_views_per_scene) break;
    views->names.push_back(scene.views[i].name);
    views->gt.push_back(scene.ResolvePath(scene.views[i].image_path));
    int nearest = -1;
    for (int j : train)
      if (nearest < 0 || std::abs(j - i) < std::abs(nearest - i)) nearest = j;
    views->blurry.push_back(nearest < 0 ? "" : scene.ResolvePath(scene.views[nearest].image_path));
    views->blurry_names.push_back(nearest < 0 ? "" : scene.views[nearest].name);
  }
}

// The views the first run rendered, without ground truth or blurry input.
void AddViewsOfRenders(const RunRecord& first, const HtmlReportOptions& options,
                       SceneViews* views) {
  std::set<std::string> stems;
  std::error_code ec;
  const fs::path renders =
      fs::path(first.path).parent_path() / first.results.value("renders_dir", "renders/test");
  for (fs::directory_iterator it(renders, ec), end; !ec && it != end; it.increment(ec))
    if (!MimeType(it->path().string()).empty()) stems.insert(it->path().stem().string());
  for (const std::string& stem : stems) {
    if (static_cast<int>(views->size()) >= options.max_views_per_scene) break;
    views->names.push_back(stem);
    views->gt.push_back("");
    views->blurry.push_back("");
    views->blurry_names.push_back("");
  }
}

// The scene folder's views, else (named in `notes`) the renders'.
SceneViews ReadSceneViews(const std::string& scene_key, const RunRecord& first,
                          const HtmlReportOptions& options, std::vector<std::string>* notes) {
  SceneViews views;
  const std::string scene_dir = first.results.value("scene_dir", "");
  bool scene_read = false;
  if (!scene_dir.empty()) {
    try {
      AddViewsOfScene(scene_dir, options, &views);
      scene_read = true;
    } catch (const std::exception& e) {
      notes->push_back("views of " + scene_key + ": scene folder " + scene_dir + " unreadable (" +
                       e.what() + "); renders only");
    }
  } else {
    notes->push_back("views of " + scene_key + ": results.json has no scene_dir; renders only");
  }
  if (!scene_read) AddViewsOfRenders(first, options, &views);
  return views;
}

// A method's render of view `name`, with its PSNR where results.json has it.
std::string RenderCellHtml(const std::string& method, const RunRecord& r, const std::string& name,
                           const HtmlReportOptions& options, int* images) {
  const fs::path run_dir = fs::path(r.path).parent_path();
  const std::string renders = r.results.value("renders_dir", "renders/test");
  const std::string path = FindImage(run_dir / renders, name);
  std::string caption = method + " seed " + std::to_string(r.seed);
  if (r.results.contains("per_image") && r.results["per_image"].contains(name)) {
    const Json& pi = r.results["per_image"][name];
    if (pi.contains("psnr") && pi["psnr"].is_number())
      caption += fmt::format(", {:.2f} dB", pi["psnr"].get<double>());
  }
  return "<td>" +
         FigureHtml(path.empty() ? (run_dir / renders / (name + ".png")).string() : path, caption,
                    options, images) +
         "</td>";
}

// One scene's table: a row per view, a column per method of `methods` that ran on it.
std::string SceneGridHtml(const std::string& scene_key,
                          const std::map<std::string, const RunRecord*>& runs,
                          const std::vector<std::string>& methods, const SceneViews& views,
                          const HtmlReportOptions& options, int* images) {
  std::string html = "<div class=\"grid-scroll\"><table class=\"views\" data-scene=\"" +
                     HtmlEscape(scene_key) +
                     "\"><thead><tr><th>view</th><th>ground truth</th><th>blurry input</th>";
  std::vector<std::string> shown;
  for (const std::string& m : methods)
    if (runs.count(m)) shown.push_back(m);
  for (const std::string& m : shown) html += "<th>" + HtmlEscape(m) + "</th>";
  html += "</tr></thead><tbody>";
  for (size_t v = 0; v < views.size(); ++v) {
    const std::string& name = views.names[v];
    const std::string blurry_caption =
        views.blurry_names[v].empty()
            ? "no blurry view"
            : "blurry training view " + views.blurry_names[v] + " (nearest)";
    html += "<tr><th class=\"row\">" + HtmlEscape(name) + "</th><td>" +
            FigureHtml(views.gt[v], views.gt[v].empty() ? "no ground truth" : "GT " + name, options,
                       images) +
            "</td><td>" + FigureHtml(views.blurry[v], blurry_caption, options, images) + "</td>";
    for (const std::string& m : shown)
      html += RenderCellHtml(m, *runs.at(m), name, options, images);
    html += "</tr>";
  }
  return html + "</tbody></table></div>";
}

}  // namespace

std::string ViewGridHtml(const std::vector<RunRecord>& records, const HtmlReportOptions& options,
                         std::vector<std::string>* notes, int* images) {
  if (options.max_views_per_scene <= 0) return "<p>Image grid disabled.</p>";
  const std::vector<std::string> methods = MethodOrder(records);
  std::map<std::string, std::map<std::string, const RunRecord*>>
      by_scene;  // scene -> method -> run
  for (const RunRecord& r : records) {
    const RunRecord*& slot = by_scene[SceneKey(r)][r.method];
    if (slot == nullptr || r.seed < slot->seed) slot = &r;
  }
  std::string html;
  for (const auto& [scene_key, runs] : by_scene) {
    const SceneViews views = ReadSceneViews(scene_key, *runs.begin()->second, options, notes);
    html += "<h3>" + HtmlEscape(scene_key) + "</h3>";
    if (views.size() == 0) {
      html += "<p>No test views.</p>";
      continue;
    }
    html += SceneGridHtml(scene_key, runs, methods, views, options, images);
  }
  return html;
}

}  // namespace wsnerf::html
