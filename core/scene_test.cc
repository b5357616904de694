#include "core/scene.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

Scene MakeScene(int n) {
  Scene scene;
  scene.name = "s";
  for (int i = 0; i < n; ++i) {
    View v;
    v.name = "view" + std::to_string(i);
    v.camera.fx = v.camera.fy = 10;
    v.camera.width = v.camera.height = 8;
    scene.views.push_back(v);
  }
  return scene;
}

TEST(SceneTest, HoldRuleIncludesIndexZero) {
  Scene scene = MakeScene(34);
  ApplyHoldSplit(&scene, 8);
  EXPECT_EQ(scene.TestIndices(), (std::vector<int>{0, 8, 16, 24, 32}));
  EXPECT_EQ(scene.TrainIndices().size(), 29u);  // BlurRF-Synth: 29 blurry + 5 sharp test views
  ApplyHoldSplit(&scene, 0);
  EXPECT_TRUE(scene.TestIndices().empty());
}

TEST(SceneTest, CheckNamesTheProblem) {
  Scene scene = MakeScene(3);
  EXPECT_NO_THROW(scene.Check());
  scene.views[2].name = "view0";
  try {
    scene.Check();
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("duplicate view name 'view0'"), std::string::npos);
  }
  scene = MakeScene(2);
  scene.near = 2;
  scene.far = 1;
  EXPECT_THROW(scene.Check(), UserError);
  scene = MakeScene(2);
  scene.views[1].camera.fx = 0;
  EXPECT_THROW(scene.Check(), UserError);
}

TEST(SceneTest, ResolvesRelativePaths) {
  Scene scene;
  scene.root = "/data/scene";
  EXPECT_EQ(scene.ResolvePath("blur/a.png"), "/data/scene/blur/a.png");
  EXPECT_EQ(scene.ResolvePath("/abs/b.png"), "/abs/b.png");
}

}  // namespace
}  // namespace wsnerf
