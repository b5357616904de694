// The estimated-pose cache without the colmap program: its content key (what it depends on and
// what it does not), cache lookups, cached failures, and the errors (datasets/colmap_scene.h).
// colmap_e2e_test and reports/colmap_matrix_e2e_test run the real program.

#include "datasets/colmap_scene.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"
#include "datasets/generator.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

class ColmapSceneTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir("colmap_scene"));
    // 9 views: test views 000 and 008 (hold 8), seven blurry training views.
    GenerateOneScene(*dir_ + "/data/scene000", BlurSplit::kMotion, false, 7, GetGeneratorPreset("tiny"), 9, 2,
                     false);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string* dir_;
};
std::string* ColmapSceneTest::dir_ = nullptr;

TEST(ColmapPoseModeTest, NamesRoundTripAndOthersAreRefused) {
  for (ColmapPoseMode m : {ColmapPoseMode::kBlurry, ColmapPoseMode::kDeblurredPlusNv}) {
    EXPECT_EQ(ParseColmapPoseMode(ColmapPoseModeName(m)), m);
  }
  // The names are part of the cache key and of wsnerf_poses.json: they must not change.
  EXPECT_STREQ(ColmapPoseModeName(ColmapPoseMode::kDeblurredPlusNv), "deblurred+nv");
  try {
    ParseColmapPoseMode("sharp");
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("'sharp'"), std::string::npos) << e.what();
  }
  ColmapRunOptions options;
  options.mode = ColmapPoseMode::kDeblurredPlusNv;
  EXPECT_THROW(options.Check(), UserError);  // needs deblurred_dir
}

TEST_F(ColmapSceneTest, KeyFollowsTheContentNotThePathOrThreads) {
  const std::string scene = *dir_ + "/data/scene000";
  ColmapSceneOptions options;
  const std::string key = ColmapSceneKey(scene, options);
  EXPECT_EQ(key.size(), 64u);
  EXPECT_EQ(ColmapSceneKey(scene, options), key);
  ColmapSceneOptions threads = options;
  threads.colmap.num_threads = 1;
  EXPECT_EQ(ColmapSceneKey(scene, threads), key);  // threads do not change what is estimated
  ColmapSceneOptions model = options;
  model.colmap.camera_model = "PINHOLE";
  EXPECT_NE(ColmapSceneKey(scene, model), key);
  // The same content elsewhere has the same key; one changed byte of one image does not.
  const std::string copy = *dir_ + "/copy/scene000";
  fs::create_directories(fs::path(copy).parent_path());
  fs::copy(scene, copy, fs::copy_options::recursive);
  EXPECT_EQ(ColmapSceneKey(copy, options), key);
  {
    std::ofstream out(copy + "/blur/003.png", std::ios::binary | std::ios::app);
    out << '\0';
  }
  EXPECT_NE(ColmapSceneKey(copy, options), key);
  // So does a sharp test view, a sharp GT of a training view, or the given poses.
  fs::remove_all(copy);
  fs::copy(scene, copy, fs::copy_options::recursive);
  {
    std::ofstream out(copy + "/images_test/001.png", std::ios::binary | std::ios::app);
    out << '\0';
  }
  EXPECT_NE(ColmapSceneKey(copy, options), key);
  fs::remove_all(copy);
  fs::copy(scene, copy, fs::copy_options::recursive);
  fs::remove(copy + "/poses_bounds.npy");
  EXPECT_NE(ColmapSceneKey(copy, options), key);
  fs::remove_all(copy);
}

TEST_F(ColmapSceneTest, LookupsCachedOutcomesAndErrors) {
  const std::string scene = *dir_ + "/data/scene000";
  const std::string cache = *dir_ + "/cache";
  ColmapSceneOptions lookup;
  lookup.lookup_only = true;
  const std::string key = ColmapSceneKey(scene, lookup);
  ColmapSceneOutcome o = PrepareColmapScene(scene, cache, lookup);
  EXPECT_EQ(o.state, ColmapSceneState::kMissing);
  EXPECT_FALSE(o.Ok());
  EXPECT_EQ(o.key, key);
  EXPECT_EQ(o.cache_dir, cache + "/scene000-" + key.substr(0, 12));
  EXPECT_FALSE(fs::exists(cache));  // a lookup writes nothing

  // A cached failure is reported as such, with how to retry.
  CreateDirectories(o.cache_dir);
  WriteJsonFile(o.cache_dir + "/" + kPosesRecordFile,
                {{"source", "colmap"}, {"status", "failed"}, {"error", "colmap: 2 of 9 views did not register: 001, 002"}});
  o = PrepareColmapScene(scene, cache, lookup);
  EXPECT_EQ(o.state, ColmapSceneState::kFailed);
  EXPECT_EQ(o.error, "colmap: 2 of 9 views did not register: 001, 002 (cached: delete " + o.cache_dir +
                         " to run colmap again)");
  EXPECT_TRUE(o.scene_dir.empty());
  // A cached success is the scene to train on, and its record is what results.json copies.
  const Json ok = {{"source", "colmap"}, {"status", "ok"}, {"registered", 9}, {"cache", key.substr(0, 12)}};
  WriteJsonFile(o.cache_dir + "/" + kPosesRecordFile, ok);
  ColmapSceneOptions run;  // not a lookup: still no colmap program needed
  run.colmap.colmap_exe = "/nonexistent/colmap";
  o = PrepareColmapScene(scene, cache, run);
  EXPECT_EQ(o.state, ColmapSceneState::kCached);
  EXPECT_EQ(o.scene_dir, o.cache_dir);
  EXPECT_EQ(o.record, ok);
  EXPECT_EQ(ReadPosesRecord(o.scene_dir), ok);
  EXPECT_EQ(ReadPosesRecord(scene), Json({{"source", "given"}}));
  EXPECT_EQ(ReadPosesRecord(*dir_ + "/nowhere"), Json({{"source", "given"}}));

  // Content not cached and no program: a UserError for the whole run, nothing left behind.
  fs::remove_all(cache);
  try {
    PrepareColmapScene(scene, cache, run);
    ADD_FAILURE() << "a missing colmap program was not an error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("could not be run"), std::string::npos) << e.what();
  }
  // A folder that is no scene: a failure of that scene (its jobs), not an exception.
  CreateDirectories(*dir_ + "/data/empty");
  o = PrepareColmapScene(*dir_ + "/data/empty", cache, run);
  EXPECT_EQ(o.state, ColmapSceneState::kFailed);
  EXPECT_NE(o.error.find("colmap: the scene cannot be read: "), std::string::npos) << o.error;
  // The stage registers the test views with the training views, from the blurry images.
  ColmapSceneOptions deblurred;
  deblurred.colmap.mode = ColmapPoseMode::kDeblurredPlusNv;
  deblurred.colmap.deblurred_dir = *dir_;
  EXPECT_THROW(PrepareColmapScene(scene, cache, deblurred), UserError);
}

}  // namespace
}  // namespace wsnerf
