#include "metrics/image_set.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/sha256.h"

namespace wsnerf {

namespace {

bool IsImageExtension(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::set<std::string> kExt = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".exr"};
  return kExt.count(ext) > 0;
}

}  // namespace

std::map<std::string, std::string> ListImagesByStem(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  WSNERF_USER_CHECK(fs::is_directory(dir, ec), dir, ": not a folder");
  std::map<std::string, std::string> images;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file() || !IsImageExtension(entry.path().extension().string())) continue;
    const std::string stem = entry.path().stem().string();
    auto [it, inserted] = images.emplace(stem, entry.path().string());
    WSNERF_USER_CHECK(inserted, dir, ": two images share the stem '", stem, "' (", it->second,
                      " and ", entry.path().string(), ")");
  }
  WSNERF_USER_CHECK(!ec, dir, ": cannot list the folder: ", ec.message());
  WSNERF_USER_CHECK(!images.empty(), dir,
                    ": no image files (png, jpg, jpeg, bmp, tif, tiff, exr) in the folder");
  return images;
}

std::vector<ImagePair> PairImagesByStem(const std::string& pred_dir, const std::string& gt_dir) {
  const auto pred = ListImagesByStem(pred_dir);
  const auto gt = ListImagesByStem(gt_dir);
  std::string only_pred, only_gt;
  std::vector<ImagePair> pairs;
  for (const auto& [stem, path] : pred) {
    auto it = gt.find(stem);
    if (it == gt.end()) {
      only_pred += (only_pred.empty() ? "" : ", ") + stem;
    } else {
      pairs.push_back({stem, path, it->second});
    }
  }
  for (const auto& [stem, path] : gt) {
    if (!pred.count(stem)) only_gt += (only_gt.empty() ? "" : ", ") + stem;
  }
  WSNERF_USER_CHECK(only_pred.empty() && only_gt.empty(), "images without a partner (pairing is by file stem):",
                    only_pred.empty() ? "" : "\n  only in " + pred_dir + ": " + only_pred,
                    only_gt.empty() ? "" : "\n  only in " + gt_dir + ": " + only_gt);
  return pairs;
}

Json ImageSetHash(const std::map<std::string, std::string>& images) {
  Json files = Json::object();
  std::string lines;
  for (const auto& [stem, path] : images) {
    const std::string h = Sha256File(path);
    files[stem] = h;
    lines += stem + " " + h + "\n";
  }
  return Json{{"sha256", Sha256Hex(lines)}, {"files", files}};
}

}  // namespace wsnerf
