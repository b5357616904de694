#pragma once
// Folders of images evaluated together (`wsnerf eval`, `wsnerf niqe-fit`): listing by file stem,
// pairing two folders, and one hash per set for the record.

#include <map>
#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

// Image files directly in `dir` (png, jpg, jpeg, bmp, tif, tiff, exr; case-insensitive),
// keyed by file stem, sorted. Throws UserError when `dir` is not a folder, holds no image, or
// two files share a stem (a.png and a.jpg).
std::map<std::string, std::string> ListImagesByStem(const std::string& dir);

struct ImagePair {
  std::string stem, pred_path, gt_path;
};
// Pairs by stem; any stem present on one side only is a UserError that lists them.
std::vector<ImagePair> PairImagesByStem(const std::string& pred_dir, const std::string& gt_dir);

// {"sha256": hash of the sorted "stem sha256\n" lines, "files": {stem: sha256}}.
Json ImageSetHash(const std::map<std::string, std::string>& images);

}  // namespace wsnerf
