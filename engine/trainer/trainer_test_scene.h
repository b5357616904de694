#pragma once
// A small analytic scene for trainer tests and benchmarks (not shipped data): a textured plane
// in front of a forward-facing camera grid, rendered exactly by ray-plane intersection; blurry
// training views average sub-frames along a camera rotation/translation in linear radiance,
// as the generator does, and sharp GT of the training views is written to images_test/.

#include <string>

#include "core/scene.h"
#include "engine/trainer/train_options.h"

namespace wsnerf::testing {

struct PlaneSceneOptions {
  int width = 48;             // pixels
  int height = 32;
  int num_views = 9;          // on a 3 x 3 grid
  int hold = 4;               // test views: 0, hold, 2 hold, ...
  double plane_depth = 3.0;   // world z of the plane (cameras at z = 0 looking at +z)
  double blur_angle = 0.0;    // rotation (radians) over the exposure of training views
  double blur_shift = 0.0;    // translation over the exposure (world units)
  int subframes = 9;          // sub-frames averaged for a blurry view
  unsigned seed = 1;          // blur directions
};

// Writes images under dir (images/, images_test/) and returns the Scene (roles by hold).
Scene MakePlaneScene(const std::string& dir, const PlaneSceneOptions& options);

// A trainer configuration small enough for a unit test on the plane scene (8 iterations of
// 4 patches of 8x8, a 6-level hash grid, 24 stratified samples per ray, checkpoints every 4).
TrainerOptions SmallTrainerOptions();
// The guided methods' small trainer: 16-px patches (the guide loss's 11x11 SSIM window needs
// >= 11), 2 per step, 16 samples per ray, the small field, the trainer's default sampling and
// occupancy schedule.
TrainerOptions SmallGuidedTrainerOptions(int iterations);
// The 32x24 plane with a 0.05 rad blur that trainer-level tests of every folder train on, made
// in a temporary folder named after `name`.
Scene MakeSmallBlurryScene(const std::string& name);

}  // namespace wsnerf::testing
