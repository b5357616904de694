// End to end: a matrix whose dataset says "poses": "colmap" (`wsnerf bench`, the real colmap
// program) on two tiny motion scenes, one of which has three blurry views replaced by a flat
// grey image (no SIFT features: they cannot register). COLMAP runs once per scene into
// runs/<matrix>/colmap/<dataset>/<scene>-<key12>/; the good scene's job trains on the estimated
// poses (its config's scene_dir is that folder, its results.json records them: 34 of 34 views,
// ATE after Sim(3) alignment to the generator's poses); the bad scene's job fails with the
// views named, in failed.json and in the tables, and the command exits 1 without a crash. A
// second run reuses both cached outcomes by content key (no COLMAP, nothing retrained).
// Measured (2 cores, niced, shared): ~15 s of COLMAP for the good scene, ~25 s for the bad one
// (three mapper runs while views are missing), ~60 s in all.

#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/image.h"
#include "core/image_io.h"
#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

testing::CommandResult Wsnerf(const std::string& args) {
  return testing::RunCommand("nice -n 19 " + std::string(WSNERF_EXE) + " " + args);
}

// The estimated-pose folders of a dataset's cache (hidden .locks/.tmp-* left out).
std::vector<std::string> CacheFolders(const std::string& root) {
  std::vector<std::string> out;
  if (!fs::is_directory(root)) return out;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && e.path().filename().string()[0] != '.') out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ColmapMatrixE2eTest, PosesFromColmapAreCachedAndUnregisteredViewsFailTheirJob) {
  if (testing::RunCommand("QT_QPA_PLATFORM=offscreen colmap help").output.find("COLMAP") ==
      std::string::npos) {
    GTEST_SKIP() << "the colmap program is not installed (Debian: apt-get install colmap)";
  }
  const std::string dir = testing::MakeTempDir("colmap_matrix_e2e");
  auto r = Wsnerf("generate --preset tiny --split motion --train-scenes 0 --test-scenes 1 "
                  "--no-preview --quiet --out " + dir + "/data");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string scenes = dir + "/data/motion/test";
  ASSERT_TRUE(fs::is_directory(scenes + "/scene000"));
  fs::copy(scenes + "/scene000", scenes + "/scene001", fs::copy_options::recursive);
  // Three training views of scene001 become a flat grey: nothing for SIFT to find.
  Image grey;
  grey.data = at::full({96, 128, 3}, 0.5f);
  for (const char* view : {"003", "010", "017"}) WriteImage(scenes + "/scene001/blur/" + view + ".png", grey);

  WriteJsonFile(dir + "/matrix.json", Json::parse(R"({
      "name": "cm", "preset": "tiny",
      "datasets": [{"name": "motion", "root": "data/motion/test", "poses": "colmap"}],
      "methods": ["nerf"], "seeds": [0],
      "overrides": ["iterations=20", "checkpoint_every=20"]})"));
  const std::string bench = "bench " + dir + "/matrix.json --runs " + dir + "/runs --threads-per-job 2";
  r = Wsnerf(bench);
  // One job failed (its scene's poses), none crashed: exit 1, the failure named.
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("1 failed (colmap)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("3 of 34 views did not register: 003, 010, 017"), std::string::npos) << r.output;

  // COLMAP ran once per scene into the cache, each folder named by the scene's content key.
  const std::string cache = dir + "/runs/cm/colmap/motion";
  const std::vector<std::string> folders = CacheFolders(cache);
  ASSERT_EQ(folders.size(), 2u) << r.output;
  EXPECT_EQ(folders[0].rfind("scene000-", 0), 0u);
  EXPECT_EQ(folders[1].rfind("scene001-", 0), 0u);
  const Json good = ReadJsonFile(cache + "/" + folders[0] + "/wsnerf_poses.json");
  EXPECT_EQ(good["status"], "ok");
  EXPECT_EQ(good["registered"], 34);
  EXPECT_EQ(folders[0], "scene000-" + good["cache"].get<std::string>());
  EXPECT_TRUE(fs::exists(cache + "/" + folders[0] + "/poses_bounds.npy"));
  EXPECT_TRUE(fs::exists(cache + "/" + folders[0] + "/colmap/sparse/0"));
  const Json bad = ReadJsonFile(cache + "/" + folders[1] + "/wsnerf_poses.json");
  EXPECT_EQ(bad["status"], "failed");
  EXPECT_EQ(bad["failed"], Json::array({"003", "010", "017"}));

  // The good scene's job trained on the estimated poses and says so.
  const std::string run = dir + "/runs/cm/motion/scene000/nerf/seed0";
  const Json config = ReadJsonFile(run + "/config.json");
  EXPECT_EQ(config["scene_dir"], fs::absolute(cache + "/" + folders[0]).lexically_normal().string());
  const Json results = ReadJsonFile(run + "/results.json");
  const Json& poses = results["poses"];
  EXPECT_EQ(poses["source"], "colmap");
  EXPECT_EQ(poses["registered"], 34);
  EXPECT_EQ(poses["cache"], good["cache"]);
  EXPECT_EQ(poses["aligned_to"], "given");
  // Estimated, not the generator's exact poses; and not garbage: the rig's camera centres
  // spread ~0.27 units and colmap_e2e_test bounds blurry-view ATE by 30% of that.
  ASSERT_TRUE(poses["ate"].is_number()) << poses;
  EXPECT_GT(poses["ate"].get<double>(), 0.0);
  EXPECT_LT(poses["ate"].get<double>(), 0.08);
  EXPECT_TRUE(results["mean"]["psnr"].is_number());

  // The bad scene's job: failed.json with the error, no results.
  const std::string bad_run = dir + "/runs/cm/motion/scene001/nerf/seed0";
  EXPECT_FALSE(fs::exists(bad_run + "/results.json"));
  const Json failed = ReadJsonFile(bad_run + "/failed.json");
  EXPECT_EQ(failed["stage"], "colmap");
  EXPECT_NE(failed["error"].get<std::string>().find("3 of 34 views did not register"), std::string::npos);

  // The tables show it as failed, with the message, beside the scene that ran.
  r = Wsnerf("tables " + dir + "/runs/cm --out " + dir + "/tables");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string table = ReadFileToString(dir + "/tables/table1.md");
  EXPECT_NE(table.find("(1 failed)"), std::string::npos) << table;
  EXPECT_NE(table.find("motion/scene001 nerf seed 0 (colmap): colmap: 3 of 34 views did not register"),
            std::string::npos)
      << table;
  const std::string per_scene = ReadFileToString(dir + "/tables/per_scene.md");
  EXPECT_NE(per_scene.find("| motion | scene001 | nerf | 0 | failed |"), std::string::npos) << per_scene;
  // The CSV's `failed` column (before the last, `not_real`, which is empty here) counts it.
  EXPECT_NE(ReadFileToString(dir + "/tables/table1.csv").find(",1,\n"), std::string::npos);

  // Again: both outcomes come from the cache (no COLMAP run), the trained job is done.
  r = Wsnerf(bench);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("colmap motion/scene000: cached, 34 of 34 views registered"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("(cached: delete"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("poses from the images"), std::string::npos) << r.output;  // COLMAP not started
  EXPECT_NE(r.output.find("2 jobs, 1 done, 0 to run, 1 failed (colmap)"), std::string::npos) << r.output;
  EXPECT_EQ(CacheFolders(cache), folders);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
