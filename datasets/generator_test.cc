#include "datasets/generator.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json_config.h"
#include "core/testing.h"
#include "datasets/procedural_scene.h"
#include "datasets/random_utils.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

// A very small preset so that a whole scene renders in about a second.
GeneratorPreset MiniPreset() {
  GeneratorPreset p = GetGeneratorPreset("tiny");
  p.width = 40;
  p.height = 28;
  p.motion_subframes = 3;
  p.aperture_samples = 4;
  p.sharp_pixel_samples = 1;
  p.shadow_samples = 1;
  return p;
}

std::map<std::string, std::string> FolderBytes(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = ReadFileToString(e.path().string());
  }
  return out;
}

TEST(Generator, PresetsFollowTheSpec) {
  GeneratorPreset tiny = GetGeneratorPreset("tiny");
  EXPECT_EQ(tiny.width, 128);
  EXPECT_EQ(tiny.height, 96);
  EXPECT_EQ(tiny.test_scenes + tiny.train_scenes, 2);
  GeneratorPreset quick = GetGeneratorPreset("quick");
  EXPECT_EQ(quick.width, 192);
  EXPECT_EQ(quick.height, 128);
  GeneratorPreset paper = GetGeneratorPreset("paper");
  EXPECT_EQ(paper.width, 600);
  EXPECT_EQ(paper.height, 400);
  EXPECT_EQ(paper.train_scenes, 65);
  EXPECT_EQ(paper.test_scenes, 10);
  EXPECT_EQ(paper.motion_subframes, 51);
  EXPECT_THROW(GetGeneratorPreset("huge"), UserError);
  GeneratorOptions o;
  EXPECT_THROW(o.Check(), UserError);  // no --out
  o.out_dir = "/tmp/x";
  o.motion_subframes = 4;
  EXPECT_THROW(o.Check(), UserError);  // even sub-frame count has no central frame
}

TEST(Generator, SameSeedGivesIdenticalBytesOnAnyThreadCount) {
  const std::string a = testing::MakeTempDir("gen_a"), b = testing::MakeTempDir("gen_b");
  GenerateOneScene(a + "/s", BlurSplit::kSb, false, 123, MiniPreset(), 9, 1, false);
  GenerateOneScene(b + "/s", BlurSplit::kSb, false, 123, MiniPreset(), 9, 3, false);
  auto fa = FolderBytes(a), fb = FolderBytes(b);
  ASSERT_FALSE(fa.empty());
  EXPECT_EQ(fa.size(), fb.size());
  for (const auto& [name, bytes] : fa) {
    ASSERT_TRUE(fb.count(name)) << name;
    EXPECT_TRUE(bytes == fb[name]) << name << " differs";
  }
  const std::string c = testing::MakeTempDir("gen_c");
  GenerateOneScene(c + "/s", BlurSplit::kSb, false, 124, MiniPreset(), 9, 2, false);
  EXPECT_NE(FolderBytes(c)["s/blur/001.png"], fa["s/blur/001.png"]);
}

TEST(Generator, MotionBlurScaleMultipliesEveryViewsBlurExtent) {
  const std::string a = testing::MakeTempDir("gen_scale1"), b = testing::MakeTempDir("gen_scale3");
  GeneratorPreset strong = MiniPreset();
  strong.motion_blur_scale = 3.0;
  Json ja = GenerateOneScene(a + "/s", BlurSplit::kMotion, true, 77, MiniPreset(), 9, 1, false);
  Json jb = GenerateOneScene(b + "/s", BlurSplit::kMotion, true, 77, strong, 9, 1, false);
  EXPECT_EQ(jb["preset"]["motion_blur_scale"].get<double>(), 3.0);
  int checked = 0;
  for (size_t i = 0; i < ja["views"].size(); ++i) {
    if (!ja["views"][i].contains("motion")) continue;
    const double pa = ja["views"][i]["motion"]["blur_pixels"].get<double>();
    const double pb = jb["views"][i]["motion"]["blur_pixels"].get<double>();
    EXPECT_NEAR(pb, 3.0 * pa, 1e-9 * pb) << "view " << i;  // same draw, scaled range
    ++checked;
  }
  EXPECT_GT(checked, 0);
  GeneratorOptions o;
  o.out_dir = "/tmp/x";
  o.motion_blur_scale = 10;  // 0.05 * 10 of the width is beyond the sampler's 0.5
  EXPECT_THROW(o.Check(), UserError);
}

TEST(Generator, SceneReadsBackWithTheExactGeneratorPoses) {
  const std::string dir = testing::MakeTempDir("gen_read") + "/scene000";
  const uint64_t seed = 77;
  Json record = GenerateOneScene(dir, BlurSplit::kMotion, true, seed, MiniPreset(), 17, 2, true);
  for (const char* f : {"hold=8", "poses_bounds.npy", "transforms.json", "generator.json"}) {
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  }
  EXPECT_TRUE(fs::exists(dir + "/linear/blur_001.exr"));
  EXPECT_TRUE(fs::exists(dir + "/linear/depth_000.exr"));
  Scene s = ReadScene(dir);
  ASSERT_EQ(s.views.size(), 17u);
  EXPECT_EQ(s.hold, 8);
  EXPECT_EQ(s.TestIndices(), (std::vector<int>{0, 8, 16}));
  EXPECT_GT(s.near, 0);
  EXPECT_GT(s.far, s.near);
  // The rig the generator used, rebuilt from the recorded seed derivation.
  ProceduralScene scene = MakeProceduralScene(internal::HashCombine(seed, 1));
  std::vector<Camera> rig = MakeForwardFacingRig(scene, internal::HashCombine(seed, 2), 40, 28, 17);
  SceneReadOptions via_json;
  via_json.pose_source = PoseSource::kTransformsJson;
  Scene t = ReadScene(dir, via_json);
  for (size_t i = 0; i < rig.size(); ++i) {
    EXPECT_LT((s.views[i].camera.world_from_camera - rig[i].world_from_camera).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((t.views[i].camera.world_from_camera - rig[i].world_from_camera).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_DOUBLE_EQ(s.views[i].camera.fx, rig[i].fx);
    if (s.views[i].role == ViewRole::kTrain) {
      EXPECT_TRUE(fs::exists(s.views[i].sharp_path)) << s.views[i].name;
    } else {
      EXPECT_TRUE(fs::exists(s.views[i].image_path));
    }
  }
  Image blur = ReadImage(s.views[1].image_path);
  EXPECT_EQ(blur.Width(), 40);
  EXPECT_EQ(blur.Height(), 28);
  // Every sampled parameter of a training view is recorded.
  const Json& v1 = record["views"][1];
  for (const char* key : {"iso", "shot", "read", "alpha"}) EXPECT_TRUE(v1["realism"].contains(key)) << key;
  EXPECT_TRUE(v1["motion"].contains("rotation"));
  EXPECT_TRUE(ReadJsonFile(dir + "/generator.json")["scene"].contains("objects"));
}

// The evaluated real-like folder holds no GT; the sharp views of its training poses go to
// OUT/real/sharp/<scene>, outside it, for the NIQE ordering check (reports/real_split_niqe.h).
TEST(Generator, RealLikeTestScenesHaveNoSharpGroundTruth) {
  const std::string out = testing::MakeTempDir("gen_real");
  const std::string dir = out + "/real/test/scene000";
  Json record = GenerateOneScene(dir, BlurSplit::kReal, true, 5, MiniPreset(), 9, 2, false);
  EXPECT_FALSE(fs::exists(dir + "/nv"));
  EXPECT_FALSE(fs::exists(dir + "/images_test"));
  const std::string sharp = out + "/real/sharp/scene000";
  EXPECT_EQ(RealSharpCheckDir(dir), sharp);
  int sharp_views = 0;
  for (const auto& entry : fs::directory_iterator(sharp)) {
    ++sharp_views;
    const std::string stem = entry.path().filename().string();
    ASSERT_TRUE(fs::exists(dir + "/blur/" + stem)) << stem;  // the same training poses
    const Image clean = ReadImage(entry.path().string());
    const Image blurry = ReadImage(dir + "/blur/" + stem);
    EXPECT_EQ(clean.Width(), blurry.Width());
    EXPECT_GT((clean.data - blurry.data).abs().mean().item<double>(), 0.005) << stem;
  }
  EXPECT_EQ(sharp_views, 7);  // 9 views, hold 8: views 0 and 8 are test views
  Scene s = ReadScene(dir);
  ASSERT_EQ(s.views.size(), 9u);
  EXPECT_TRUE(s.views[0].image_path.empty());
  EXPECT_TRUE(s.views[8].image_path.empty());
  EXPECT_FALSE(s.views[1].image_path.empty());
  EXPECT_TRUE(s.views[1].sharp_path.empty());
  double iso = record["views"][1]["realism"]["iso"];
  EXPECT_GE(iso, 1600);
  EXPECT_LE(iso, 6400);
  EXPECT_LT(record["low_light_factor"].get<double>(), 0.5);
}

// Every split at 40x28, one test and one training scene, 9 views, few samples.
GeneratorOptions SmallOptions(const std::string& out) {
  GeneratorOptions o;
  o.out_dir = out;
  o.width = 40;
  o.height = 28;
  o.test_scenes = 1;
  o.train_scenes = 1;
  o.motion_subframes = 3;
  o.aperture_samples = 3;
  o.num_views = 9;
  o.threads = 2;
  o.progress = false;
  return o;
}

TEST(Generator, GenerateWritesTheDocumentedLayoutAndPreview) {
  const std::string out = testing::MakeTempDir("gen_all");
  GeneratorResult r = Generate(SmallOptions(out));
  ASSERT_EQ(r.scenes.size(), 7u);  // motion, defocus, sb: test + train; real: test only
  for (const char* d : {"motion/test/scene000", "motion/train/scene000", "defocus/train/scene000",
                        "sb/test/scene000", "real/test/scene000"}) {
    EXPECT_TRUE(fs::exists(out + "/" + d + "/poses_bounds.npy")) << d;
  }
  ASSERT_TRUE(fs::exists(out + "/preview.png"));
  Image preview = ReadImage(out + "/preview.png");
  EXPECT_EQ(preview.Width(), 4 * 40 + 5 * 4);
  EXPECT_EQ(preview.Height(), 4 * (28 + 4) + 4);
  Json j = ReadJsonFile(out + "/generator.json");
  EXPECT_EQ(j["scenes"].size(), 7u);
  EXPECT_EQ(j["preset"]["width"], 40);
  EXPECT_EQ(j["preset"]["real_scale"], 1);
  EXPECT_TRUE(fs::is_directory(out + "/real/sharp/scene000"));
}

TEST(Generator, RealScaleEnlargesOnlyTheRealLikeSplit) {
  const std::string out = testing::MakeTempDir("gen_real_scale");
  GeneratorOptions o = SmallOptions(out);
  o.splits = {BlurSplit::kMotion, BlurSplit::kReal};
  o.real_scale = 2;
  o.train_scenes = 0;
  o.write_preview = false;
  Generate(o);
  EXPECT_EQ(ReadImage(out + "/motion/test/scene000/blur/001.png").Width(), 40);
  const Image real = ReadImage(out + "/real/test/scene000/blur/001.png");
  EXPECT_EQ(real.Width(), 80);
  EXPECT_EQ(real.Height(), 56);
  EXPECT_EQ(ReadImage(out + "/real/sharp/scene000/001.png").Width(), 80);
  EXPECT_EQ(ReadJsonFile(out + "/generator.json")["preset"]["real_scale"], 2);
  o.real_scale = 9;
  EXPECT_THROW(o.Check(), UserError);
}

}  // namespace
}  // namespace wsnerf
