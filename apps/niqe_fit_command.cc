// wsnerf niqe-fit: fits a NIQE pristine model (mean and covariance of the 36 features) from a
// folder of sharp images, with the release's sharpness-based patch selection.

#include <cstdio>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/error.h"
#include "metrics/image_set.h"
#include "metrics/niqe.h"

namespace wsnerf {

int RunNiqeFitCommand(int argc, char** argv) {
  CLI::App app("Fit a NIQE pristine model from a folder of sharp images (estimatemodelparam.m)",
               argv[0]);
  std::string dir, out, gray = "rgb2gray";
  NiqeFitOptions options;
  app.add_option("dir", dir, "Folder of sharp (pristine) images")->required();
  app.add_option("--out", out, "Model JSON to write (use with eval --niqe-model)")->required();
  app.add_option("--block-size", options.block_size, "Patch side at full scale")
      ->capture_default_str();
  app.add_option("--sharpness-threshold", options.sharpness_threshold,
                 "Keep patches whose mean local sigma exceeds this fraction of the image's maximum")
      ->capture_default_str();
  app.add_option("--gray", gray, "rgb2gray | ycbcr")->capture_default_str();
  return ParseAndRun(app, argc, argv, [&] {
    options.gray = ParseNiqeGray(gray);
    options.Check();
    const auto images = ListImagesByStem(dir);
    std::vector<std::string> paths;
    for (const auto& [stem, path] : images) paths.push_back(path);
    std::fprintf(stderr, "niqe-fit: %zu images from %s\n", paths.size(), dir.c_str());
    const NiqeFitResult fit = FitNiqeModel(paths, options);
    const Json info = {{"images", fit.images},
                       {"patches_total", fit.patches_total},
                       {"patches_kept", fit.patches_kept},
                       {"block_size", options.block_size},
                       {"sharpness_threshold", options.sharpness_threshold},
                       {"gray", gray},
                       {"source_dir", dir},
                       {"source", ImageSetHash(images)}};
    WriteNiqeModelJson(out, fit.model, info);
    std::printf("niqe-fit: %lld of %lld patches kept from %lld images; wrote %s\n",
                static_cast<long long>(fit.patches_kept), static_cast<long long>(fit.patches_total),
                static_cast<long long>(fit.images), out.c_str());
    return kExitOk;
  });
}

}  // namespace wsnerf
