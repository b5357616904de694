// `wsnerf colmap`: COLMAP pose preprocessing (SPEC 3.3) and, with --gt, the pose error against
// the scene's ground-truth poses after a robust Sim(3) alignment.

#include <cstdio>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/error.h"
#include "core/json_config.h"
#include "datasets/colmap_runner.h"
#include "datasets/scene_io.h"

namespace wsnerf {

int RunColmapCommand(int argc, char** argv) {
  CLI::App app(
      "Estimate poses with the colmap program (CPU SIFT, single camera, exhaustive guided matching, "
      "mapper); writes sparse/0, poses_bounds.npy and transforms.json. With --gt, aligns to the "
      "scene's ground-truth poses (Sim(3), Huber, Ceres) and reports ATE and rotation error.",
      argv[0]);
  std::string scene_dir, report;
  bool gt = false, verbose = false;
  ColmapRunOptions options;
  app.add_option("--scene", scene_dir, "Scene folder (BlurRF or LLFF layout)")->required();
  std::string mode = ColmapPoseModeName(options.mode);
  app.add_option("--mode", mode, "blurry | deblurred+nv")->capture_default_str();
  app.add_option("--deblurred", options.deblurred_dir,
                 "Folder of deblurred training views (same stems), for --mode deblurred+nv");
  app.add_flag("--gt", gt, "Compare with the scene's ground-truth poses (poses_bounds.npy / transforms.json)");
  app.add_option("--colmap", options.colmap_exe, "The colmap program")->capture_default_str();
  app.add_option("--camera-model", options.camera_model, "SIMPLE_PINHOLE | PINHOLE")->capture_default_str();
  app.add_option("--out", options.output_dir,
                 "Output folder (default: the scene folder if it has no poses yet, else DIR/colmap_<mode>)");
  app.add_option("--workspace", options.workspace, "COLMAP workspace (default DIR/colmap_work)");
  app.add_option("--threads", options.num_threads, "COLMAP threads (-1 = all)")->capture_default_str();
  app.add_option("--mapper-attempts", options.mapper_attempts,
                 "Run the mapper again with the next seed while views stay unregistered, up to N times")
      ->capture_default_str();
  app.add_flag("--no-nv", [&](int64_t) { options.include_nv = false; },
               "Mode blurry: do not register the sharp nv/ views");
  app.add_flag("--gpu", options.use_gpu, "Let COLMAP use its GPU SIFT");
  app.add_option("--report", report, "Write the result as JSON to this file");
  app.add_flag("--verbose", verbose, "Show COLMAP's own output");
  return ParseAndRun(app, argc, argv, [&] {
    options.mode = ParseColmapPoseMode(mode);
    options.quiet = !verbose;
    Scene gt_scene;
    if (gt) gt_scene = ReadScene(scene_dir);  // before colmap writes anything
    ColmapRunResult result = RunColmap(scene_dir, options);
    std::printf("%s: registered %zu of %zu images in %.1fs\n", result.version.text.c_str(),
                result.registered.size(), result.image_names.size(), result.seconds);
    for (const std::string& name : result.failed) std::printf("  not registered: %s\n", name.c_str());
    if (!result.output_dir.empty()) {
      std::printf("wrote %s/sparse/0%s\n", result.output_dir.c_str(),
                  result.wrote_pose_files ? ", poses_bounds.npy, transforms.json" : "");
      if (!result.wrote_pose_files) {
        std::printf("  (poses_bounds.npy / transforms.json need every view registered: not written)\n");
      }
    }
    Json j{{"scene", scene_dir},
           {"colmap_version", result.version.text},
           {"mode", ColmapPoseModeName(options.mode)},
           {"images", result.image_names},
           {"registered", result.registered},
           {"mapper_attempts", result.mapper_attempts},
           {"failed", result.failed},
           {"output_dir", result.output_dir},
           {"seconds", result.seconds}};
    if (gt) {
      GtComparison cmp = CompareToGroundTruth(result.scene, gt_scene);
      auto line = [](const char* what, const PoseErrors& e) {
        if (e.count == 0) return;
        std::printf("  %-6s %2d views  ATE %.5f (max %.5f)  rotation %.4f deg (max %.4f)\n", what,
                    e.count, e.ate_rmse, e.ate_max, e.rotation_mean_deg, e.rotation_max_deg);
      };
      std::printf("aligned to ground truth (scale %.5f):\n", cmp.gt_from_estimate.scale);
      line("all", cmp.all);
      line("train", cmp.train);
      line("test", cmp.test);
      auto ej = [](const PoseErrors& e) {
        return Json{{"count", e.count}, {"ate_rmse", e.ate_rmse}, {"ate_max", e.ate_max},
                    {"rotation_mean_deg", e.rotation_mean_deg}, {"rotation_max_deg", e.rotation_max_deg}};
      };
      j["gt"] = {{"scale", cmp.gt_from_estimate.scale}, {"all", ej(cmp.all)}, {"train", ej(cmp.train)},
                 {"test", ej(cmp.test)}};
    }
    if (!report.empty()) WriteJsonFile(report, j);
    return kExitOk;
  });
}

}  // namespace wsnerf
