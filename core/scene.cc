#include "core/scene.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "core/error.h"

namespace wsnerf {

std::string ViewRoleName(ViewRole role) { return EnumName(role); }

bool IsHoldTestIndex(int index, int hold) { return hold > 0 && index % hold == 0; }

void ApplyHoldSplit(Scene* scene, int hold) {
  scene->hold = hold;
  for (size_t i = 0; i < scene->views.size(); ++i) {
    scene->views[i].role = IsHoldTestIndex(static_cast<int>(i), hold) ? ViewRole::kTest
                                                                       : ViewRole::kTrain;
  }
}

std::vector<int> Scene::TrainIndices() const {
  std::vector<int> out;
  for (size_t i = 0; i < views.size(); ++i)
    if (views[i].role == ViewRole::kTrain) out.push_back(static_cast<int>(i));
  return out;
}

std::vector<int> Scene::TestIndices() const {
  std::vector<int> out;
  for (size_t i = 0; i < views.size(); ++i)
    if (views[i].role == ViewRole::kTest) out.push_back(static_cast<int>(i));
  return out;
}

std::string Scene::ResolvePath(const std::string& path) const {
  if (path.empty() || std::filesystem::path(path).is_absolute() || root.empty()) return path;
  return (std::filesystem::path(root) / path).string();
}

void Scene::Check() const {
  const std::string where = "scene '" + (root.empty() ? name : root) + "'";
  WSNERF_USER_CHECK(!views.empty(), where, ": has no views");
  WSNERF_USER_CHECK(std::isfinite(near) && std::isfinite(far) && near >= 0 && near < far, where,
                    ": needs 0 <= near < far (near=", near, ", far=", far, ")");
  WSNERF_USER_CHECK(std::isfinite(scale) && scale > 0, where, ": scale must be positive");
  WSNERF_USER_CHECK(hold >= 0, where, ": hold must be >= 0");
  std::set<std::string> names;
  for (const View& view : views) {
    WSNERF_USER_CHECK(!view.name.empty(), where, ": a view has an empty name");
    WSNERF_USER_CHECK(names.insert(view.name).second, where, ": duplicate view name '", view.name,
                      "'");
    try {
      view.camera.Check();
    } catch (const UserError& e) {
      throw UserError(where + ": view '" + view.name + "': " + e.what());
    }
  }
}

}  // namespace wsnerf
