// The generator's presets and options (datasets/generator.h): split names, the tiny / quick /
// paper presets and the checks of a run's options.
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "datasets/generator.h"

namespace wsnerf {

std::string BlurSplitName(BlurSplit split) {
  return EnumName(split);
}

BlurSplit ParseBlurSplit(const std::string& name) {
  return ParseEnum<BlurSplit>(name, "split");
}

const std::vector<BlurSplit>& AllBlurSplits() {
  static const std::vector<BlurSplit> kAll = {BlurSplit::kMotion, BlurSplit::kDefocus,
                                              BlurSplit::kSb, BlurSplit::kReal};
  return kAll;
}

std::string RealSharpCheckDir(const std::string& real_test_scene_dir) {
  const std::filesystem::path dir(real_test_scene_dir);
  return (dir.parent_path().parent_path() / "sharp" / dir.filename()).string();
}

void GeneratorPreset::Check() const {
  WSNERF_USER_CHECK(width >= 16 && height >= 16 && width <= 8192 && height <= 8192,
                    "generator preset '", name, "': image size ", width, "x", height,
                    " must be within 16..8192");
  WSNERF_USER_CHECK(test_scenes >= 0 && train_scenes >= 0 && test_scenes + train_scenes >= 1,
                    "generator preset '", name, "': needs at least one scene per split");
  WSNERF_USER_CHECK(motion_subframes >= 1 && motion_subframes % 2 == 1, "generator preset '", name,
                    "': motion_subframes ", motion_subframes, " must be odd (central sub-frame = GT)");
  WSNERF_USER_CHECK(aperture_samples >= 1, "generator preset '", name, "': aperture_samples must be >= 1");
  // 0.05 * scale must stay below MotionSamplerOptions' 0.5 of the width.
  WSNERF_USER_CHECK(motion_blur_scale > 0 && motion_blur_scale < 10, "generator preset '", name,
                    "': motion_blur_scale ", motion_blur_scale, " must be in (0, 10)");
  WSNERF_USER_CHECK(pixel_samples >= 1 && sharp_pixel_samples >= 1 && shadow_samples >= 1,
                    "generator preset '", name, "': sample counts must be >= 1");
  WSNERF_USER_CHECK(real_scale >= 1 && real_scale <= 8 && width * real_scale <= 8192 &&
                        height * real_scale <= 8192,
                    "generator preset '", name, "': real_scale ", real_scale,
                    " must be in 1..8 with the scaled size within 8192");
}

GeneratorPreset GeneratorPreset::ForSplit(BlurSplit split) const {
  GeneratorPreset p = *this;
  if (split == BlurSplit::kReal) {
    p.width *= real_scale;
    p.height *= real_scale;
  }
  return p;
}

GeneratorPreset GetGeneratorPreset(const std::string& name) {
  GeneratorPreset p;
  p.name = name;
  if (name == "tiny") {
    // CI: the smallest size on which NIQE has one 96x96 block.
    p.width = 128; p.height = 96;
    p.test_scenes = 1; p.train_scenes = 1;
    p.motion_subframes = 7; p.aperture_samples = 8;
    p.pixel_samples = 1; p.sharp_pixel_samples = 2; p.shadow_samples = 2;
  } else if (name == "quick") {
    p.width = 192; p.height = 128;
    p.test_scenes = 1; p.train_scenes = 2;
    p.motion_subframes = 9; p.aperture_samples = 12;
    p.pixel_samples = 1; p.sharp_pixel_samples = 2; p.shadow_samples = 2;
  } else if (name == "paper") {
    // BlurRF-Synth: 65 training + 10 test scenes per blur type, 600x400, 51 sub-frames.
    p.width = 600; p.height = 400;
    p.test_scenes = 10; p.train_scenes = 65;
    p.motion_subframes = 51; p.aperture_samples = 51;
    p.pixel_samples = 1; p.sharp_pixel_samples = 4; p.shadow_samples = 4;
  } else {
    throw UserError("unknown generator preset '" + name + "' (tiny, quick, paper)");
  }
  return p;
}

void GeneratorOptions::Check() const {
  WSNERF_USER_CHECK(!out_dir.empty(), "generate: --out DIR is required");
  WSNERF_USER_CHECK(!splits.empty(), "generate: no split selected");
  WSNERF_USER_CHECK(threads >= 0, "generate: threads must be >= 0");
  WSNERF_USER_CHECK(num_views >= 9 && num_views <= 1000, "generate: num_views ", num_views,
                    " must be in [9, 1000] (hold=8 needs at least two test views)");
  ResolvedPreset().Check();
}

GeneratorPreset GeneratorOptions::ResolvedPreset() const {
  GeneratorPreset p = GetGeneratorPreset(preset);
  if (width > 0) p.width = width;
  if (height > 0) p.height = height;
  if (test_scenes >= 0) p.test_scenes = test_scenes;
  if (train_scenes >= 0) p.train_scenes = train_scenes;
  if (motion_subframes > 0) p.motion_subframes = motion_subframes;
  if (aperture_samples > 0) p.aperture_samples = aperture_samples;
  if (motion_blur_scale > 0) p.motion_blur_scale = motion_blur_scale;
  if (real_scale > 0) p.real_scale = real_scale;
  if (sharp_pixel_samples > 0) p.sharp_pixel_samples = sharp_pixel_samples;
  return p;
}

}  // namespace wsnerf
