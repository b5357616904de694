// `wsnerf generate`: the BlurRF-like generator (SPEC 3.2). Layout of the output: datasets/generator.h.

#include <cstdio>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/progress.h"
#include "datasets/generator.h"

namespace wsnerf {

int RunGenerateCommand(int argc, char** argv) {
  CLI::App app(
      "Generate BlurRF-like scenes: procedural rooms rendered by our CPU ray tracer, degraded by "
      "motion blur, defocus, both (sb) or low-light motion blur (real), plus RSBlur noise/ISP. "
      "Writes OUT/<split>/<test|train>/<scene>/ (blur/, nv/, images_test/, hold=8, "
      "poses_bounds.npy, transforms.json, generator.json) and OUT/preview.png.",
      argv[0]);
  GeneratorOptions options;
  std::string split = "all";
  int threads = 0;
  bool no_preview = false, quiet = false;
  app.add_option("--preset", options.preset, "tiny | quick | paper")->capture_default_str();
  app.add_option("--split", split, "motion | defocus | sb | real | all")->capture_default_str();
  app.add_option("--seed", options.seed, "Seed of the whole data set")->capture_default_str();
  app.add_option("--out", options.out_dir, "Output folder")->required();
  app.add_option("--width", options.width, "Override the preset's image width");
  app.add_option("--height", options.height, "Override the preset's image height");
  app.add_option("--test-scenes", options.test_scenes, "Override: test scenes per split");
  app.add_option("--train-scenes", options.train_scenes, "Override: training scenes per split");
  app.add_option("--subframes", options.motion_subframes, "Override: motion sub-frames (odd)");
  app.add_option("--aperture-samples", options.aperture_samples, "Override: aperture samples");
  app.add_option("--motion-blur-scale", options.motion_blur_scale,
                 "Override: multiply the motion-blur extent range (1.5-5% of the width)");
  app.add_option("--sharp-samples", options.sharp_pixel_samples,
                 "Override: primary samples per pixel of the sharp renders");
  app.add_option("--real-scale", options.real_scale,
                 "Override: the real-like split's size as a multiple of the preset's (NIQE's "
                 "96-px blocks)");
  app.add_flag("--linear-exr", options.write_linear_exr,
               "Also write linear EXR radiance, depth and saturation masks under linear/");
  app.add_flag("--no-preview", no_preview, "Do not write preview.png");
  app.add_flag("--quiet", quiet, "No progress lines");
  app.add_option("--threads", threads, "Renderer threads (0 = all cores; output does not depend on it)")
      ->check(CLI::NonNegativeNumber);
  return ParseAndRun(app, argc, argv, [&] {
    options.splits = split == "all" ? AllBlurSplits() : std::vector<BlurSplit>{ParseBlurSplit(split)};
    options.threads = threads;
    options.write_preview = !no_preview;
    options.progress = !quiet;
    GeneratorResult result = Generate(options);
    std::printf("generated %zu scenes in %s under %s\n", result.scenes.size(),
                FormatDuration(result.seconds).c_str(), options.out_dir.c_str());
    if (!result.preview_path.empty()) std::printf("preview: %s\n", result.preview_path.c_str());
    return kExitOk;
  });
}

}  // namespace wsnerf
