#pragma once
// Scene model (SPEC section 2): ordered views with cameras and roles, optional sharp GT of
// training views, bounds, scale, color space and the hold split rule.

#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/enum_names.h"
#include "core/image.h"

namespace wsnerf {

enum class ViewRole { kTrain, kTest };
WSNERF_ENUM_NAMES(ViewRole, {{ViewRole::kTrain, "train"}, {ViewRole::kTest, "test"}})
std::string ViewRoleName(ViewRole role);

struct View {
  std::string name;          // file stem, unique within the scene
  std::string image_path;    // absolute or relative to Scene::root
  Camera camera;
  ViewRole role = ViewRole::kTrain;
  std::string sharp_path;    // sharp GT of a training view, empty when not available
};

struct Scene {
  std::string root;          // folder the scene was read from
  std::string name;
  std::vector<View> views;   // sorted order of the source
  double near = 0.0, far = 1.0;
  double scale = 1.0;        // world units per scene unit, as recorded by the source
  ColorSpace color_space = ColorSpace::kSrgb;
  int hold = 8;              // every hold-th view (index 0 included) is a test view; 0 = none

  std::vector<int> TrainIndices() const;
  std::vector<int> TestIndices() const;
  // Path of a view's image resolved against root.
  std::string ResolvePath(const std::string& path) const;
  // Throws UserError naming the scene and the field: unique names, valid cameras, near < far.
  void Check() const;
};

// The Deblur-NeRF / BlurRF convention: indices 0, hold, 2*hold, ... of n are test views.
bool IsHoldTestIndex(int index, int hold);
// Assigns roles of all views by the hold rule (views must already be in sorted order).
void ApplyHoldSplit(Scene* scene, int hold);

}  // namespace wsnerf
