#pragma once
// Tests only: a small synthetic folder of runs for the HTML report (no training): a BlurRF-like
// motion scene (blur/ training views, nv/ sharp test views 000 and 008, hold=8) and a real-like
// scene whose results.json names no scene folder; per (dataset, scene, method, seed) a
// results.json, renders/test/<view>.png and telemetry.jsonl (ctrl_* keys for ws-nerf). And, in
// memory only, records whose paired tests put the significance dagger on known cells.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/json_config.h"
#include "reports/result_store.h"

namespace wsnerf::testing {

// A 48x32 PNG: a gradient tinted by `hue` and blurred by `blur` pixels.
inline void WriteFakePng(const std::string& path, int hue, int blur) {
  cv::Mat image(32, 48, CV_8UC3);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>((x * 5 + hue) % 256),
                                            static_cast<uint8_t>((y * 7 + 2 * hue) % 256),
                                            static_cast<uint8_t>(((x / 8 + y / 8) % 2) * 200));
  if (blur > 0) {
    cv::Mat out = image.clone();
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        cv::Vec3i sum(0, 0, 0);
        for (int k = -blur; k <= blur; ++k)
          sum += cv::Vec3i(image.at<cv::Vec3b>(y, std::clamp(x + k, 0, image.cols - 1)));
        out.at<cv::Vec3b>(y, x) = cv::Vec3b(sum / (2 * blur + 1));
      }
    image = out;
  }
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  cv::imwrite(path, image);
}

// Writes <root>/data/... and <root>/runs/fake/...; returns the runs folder.
inline std::string WriteFakeRuns(const std::string& root) {
  namespace fs = std::filesystem;
  const std::string scene_dir = root + "/data/motion/test/scene000";
  for (int i = 0; i < 10; ++i) {
    const std::string stem = "00" + std::to_string(i);
    if (i % 8 == 0) WriteFakePng(scene_dir + "/nv/" + stem + ".png", 10 * i, 0);
    else WriteFakePng(scene_dir + "/blur/" + stem + ".png", 10 * i, 3);
  }
  WriteFileAtomic(scene_dir + "/hold=8", "");
  const std::string runs = root + "/runs/fake";
  struct Method {
    std::string name;
    double psnr;
  };
  const std::vector<Method> methods = {
      {"nerf", 20.0}, {"bad-nerf", 22.0}, {"ws-nerf", 23.0}, {"ws-nerf/no-mamba", 22.8}};
  int hue = 0;
  for (const std::string dataset : {"motion", "real"}) {
    for (const Method& m : methods) {
      if (dataset == std::string("real") && m.name != "nerf" && m.name != "ws-nerf") continue;
      for (int seed = 0; seed < 3; ++seed) {
        const std::string dir = runs + "/" + dataset + "/scene000/" + m.name + "/seed" + std::to_string(seed);
        fs::create_directories(dir);
        const double psnr = m.psnr + 0.3 * seed;
        Json mean;
        Json per_image = Json::object();
        if (dataset == std::string("motion")) {
          mean = {{"psnr", psnr}, {"ssim_deblurnerf", 0.5 + psnr / 100}, {"lpips_alex", "absent"}};
          for (const char* view : {"000", "008"}) {
            per_image[view] = {{"psnr", psnr + (view[1] == '0' ? 0.1 : -0.1)}};
            WriteFakePng(dir + "/renders/test/" + view + ".png", hue, 1);
          }
        } else {
          mean = {{"niqe", 6.0 - psnr / 10}, {"arniqa", "absent"}};
          for (const char* view : {"000", "008"}) WriteFakePng(dir + "/renders/test/" + view + ".png", hue, 2);
        }
        hue += 37;
        Json results = {{"method", m.name}, {"dataset", dataset}, {"scene", "scene000"},
                        {"seed", seed}, {"protocol", dataset == std::string("motion") ? "blurrf" : "real"},
                        {"preset", "tiny"}, {"mean", mean}, {"per_image", per_image},
                        {"renders_dir", "renders/test"},
                        {"timings", {{"train_seconds", 12.5}, {"rays_per_second", 20000.0},
                                     {"peak_memory_bytes", 4.0e8}}},
                        {"environment", {{"git_commit", "abc123"}}}};
        if (dataset == std::string("motion")) results["scene_dir"] = scene_dir;
        WriteJsonFile(dir + "/results.json", results);
        std::string telemetry;
        for (int step = 0; step <= 200; step += 10) {
          Json line = {{"step", step}, {"loss", 0.1 * std::exp(-step / 80.0) + 0.001},
                       {"probe_psnr", psnr - 10 * std::exp(-step / 60.0)}};
          if (m.name.rfind("ws-nerf", 0) == 0) {
            line["ctrl_confidence"] = 0.5 + 0.4 * std::tanh(step / 100.0);
            line["ctrl_damp"] = 0.9;
            for (int k = 0; k < 3; ++k) line["ctrl_route_" + std::to_string(k)] = (k + 1 + step / 100.0) / 6.0;
            line["ctrl_reward"] = step == 50 ? Json() : Json(std::sin(step / 30.0));  // null = NaN
            line["ctrl_other"] = true;
          }
          telemetry += line.dump() + "\n";
        }
        WriteFileAtomic(dir + "/telemetry.jsonl", telemetry);
      }
    }
  }
  return runs;
}

// Records of one motion scene, six seeds each, for three methods of Table I: six (scene, seed)
// pairs, so that the paired sign-flip test (reports/significance.h) can reach 5% (its smallest
// p-value is 2 / 2^6 = 0.031) but need not. Per column of Table I's motion group:
//   PSNR (higher is better): alpha best; beta 1 dB below it on every seed (p = 0.031); gamma
//     above or below it by turns (p = 0.56: the dagger).
//   SSIM: gamma best; alpha 0.05 below it on every seed (p = 0.031); beta above or below it by
//     turns (p = 0.56: the dagger).
//   LPIPS (lower is better): alpha best; beta and gamma worse on every seed (p = 0.031 each).
// So Table I's daggers are exactly (gamma, PSNR) and (beta, SSIM). Each record's folder is
// below `root` and holds nothing (the report notes the missing telemetry and renders).
inline std::vector<RunRecord> SignificanceRecords(const std::string& root) {
  const double kTurns[6] = {0.3, -0.4, 0.2, -0.5, 0.3, -0.6};  // sum -0.7: below on average
  std::vector<RunRecord> records;
  for (const std::string method : {"alpha", "beta", "gamma"}) {
    for (int seed = 0; seed < 6; ++seed) {
      const double psnr_alpha = 30 + 0.1 * seed, ssim_gamma = 0.8 + 0.01 * seed,
                   lpips_alpha = 0.2 + 0.01 * seed;
      double psnr = psnr_alpha, ssim = ssim_gamma, lpips = lpips_alpha;
      if (method == "alpha") {
        ssim = ssim_gamma - 0.05;
      } else if (method == "beta") {
        psnr = psnr_alpha - 1;
        ssim = ssim_gamma + kTurns[seed] / 20;
        lpips = lpips_alpha + 0.1;
      } else {
        psnr = psnr_alpha + kTurns[seed];
        lpips = lpips_alpha + 0.05;
      }
      RunRecord r;
      r.path = root + "/" + method + "/seed" + std::to_string(seed) + "/results.json";
      r.method = method;
      r.dataset = "motion";
      r.scene = "scene000";
      r.seed = static_cast<uint64_t>(seed);
      r.protocol = "blurrf";
      r.mean = {{"psnr", psnr}, {"ssim_deblurnerf", ssim}, {"lpips_alex", lpips}};
      r.results = {{"method", method}, {"dataset", r.dataset}, {"scene", r.scene},
                   {"seed", seed},     {"mean", r.mean}};
      records.push_back(r);
    }
  }
  return records;
}

}  // namespace wsnerf::testing
