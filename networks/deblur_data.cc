#include "networks/deblur_data.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/image.h"
#include "core/image_io.h"
#include "datasets/scene_io.h"
#include "networks/deblur_training.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace deblur {
namespace {

at::Tensor ReadChw(const std::string& path) {
  return ToSrgb(ReadImage(path)).data.permute({2, 0, 1}).contiguous();
}

}  // namespace

DeblurData LoadDeblurData(const std::string& data_dir, const std::vector<std::string>& scenes,
                          int validation_every, bool need_poses) {
  DeblurData data;
  for (const std::string& relative : scenes) {
    SceneReadOptions read;
    read.require_poses = need_poses;
    const Scene scene = ReadScene((fs::path(data_dir) / relative).string(), read);
    const std::vector<int> train = scene.TrainIndices();
    std::vector<int> slots;
    for (size_t k = 0; k < train.size(); ++k) {
      const View& v = scene.views[train[k]];
      WSNERF_USER_CHECK(!v.sharp_path.empty(), scene.root, ": training view '", v.name,
                        "' has no sharp GT in images_test/ (train-deblur needs every pair)");
      DeblurView view;
      view.split = fs::path(relative).begin()->string();
      view.scene = relative;
      view.name = v.name;
      view.blurry = ReadChw(scene.ResolvePath(v.image_path));
      view.sharp = ReadChw(scene.ResolvePath(v.sharp_path));
      WSNERF_USER_CHECK(view.blurry.sizes() == view.sharp.sizes(), scene.ResolvePath(v.sharp_path),
                        ": size differs from the blurry view");
      view.validation = (static_cast<int>(k) % validation_every) == validation_every - 1;
      (view.validation ? data.validation : data.train)
          .push_back(static_cast<int>(data.views.size()));
      slots.push_back(static_cast<int>(data.views.size()));
      data.views.push_back(std::move(view));
    }
    data.scenes.push_back(scene);
    data.scene_names.push_back(relative);
    data.scene_views.push_back(slots);
  }
  WSNERF_USER_CHECK(!data.train.empty() && !data.validation.empty(), data_dir,
                    ": too few training views for a split into training and validation views");
  return data;
}

void CheckCropsFit(const DeblurData& data, int crop_size) {
  for (const DeblurView& v : data.views) {
    WSNERF_USER_CHECK(v.blurry.size(1) >= crop_size && v.blurry.size(2) >= crop_size, v.scene, "/",
                      v.name, ": image ", v.blurry.size(2), "x", v.blurry.size(1),
                      " is smaller than crop_size ", crop_size);
  }
}

}  // namespace deblur

std::vector<std::string> FindDeblurTrainingScenes(const std::string& data_dir) {
  std::vector<std::string> scenes;
  std::error_code ec;
  std::vector<fs::path> splits;
  for (const auto& entry : fs::directory_iterator(data_dir, ec)) {
    if (entry.is_directory() && fs::is_directory(entry.path() / "train"))
      splits.push_back(entry.path());
  }
  std::sort(splits.begin(), splits.end());
  for (const fs::path& split : splits) {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(split / "train", ec)) {
      if (entry.is_directory() && fs::is_directory(entry.path() / "blur") &&
          fs::is_directory(entry.path() / "images_test")) {
        names.push_back(entry.path().filename().string());
      }
    }
    std::sort(names.begin(), names.end());
    for (const std::string& n : names) {
      scenes.push_back((split.filename() / "train" / n).string());
    }
  }
  WSNERF_USER_CHECK(!scenes.empty(), data_dir,
                    ": no training scenes (<split>/train/<scene>/ with blur/ and images_test/); "
                    "make them with `wsnerf generate`");
  return scenes;
}

}  // namespace wsnerf
