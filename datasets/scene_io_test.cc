#include "datasets/scene_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/npy.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

Camera MakeCamera(int i) {
  Camera c;
  c.width = 16;
  c.height = 12;
  c.fx = c.fy = 14.5;
  c.cx = 8;
  c.cy = 6;
  Eigen::Matrix3d r = (Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(0.05 * i - 0.2, Eigen::Vector3d(1, 0.3, 0).normalized()))
                          .toRotationMatrix();
  c.world_from_camera.block<3, 3>(0, 0) = r;
  c.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(0.1 * i, -0.05 * i, 0.02 * i * i);
  return c;
}

void WriteDummyImage(const std::string& path) {
  Image im;
  im.data = at::full({12, 16, 3}, 0.5f);
  WriteImage(path, im);
}

// A BlurRF scene: 10 views, hold=4 (test views 0, 4, 8), poses_bounds.npy and images_test/.
Scene MakeBlurRfScene(const std::string& dir, bool numeric_names = false) {
  Scene s;
  s.root = dir;
  s.name = fs::path(dir).filename().string();
  s.near = 0.5;
  s.far = 9.0;
  s.hold = 4;
  for (int i = 0; i < 10; ++i) {
    View v;
    v.name = numeric_names ? "00" + std::to_string(i) : "img" + std::to_string(100 + i);
    bool test = i % 4 == 0;
    v.image_path = (test ? "nv/" : "blur/") + v.name + ".png";
    v.camera = MakeCamera(i);
    CreateDirectories(dir + (test ? "/nv" : "/blur"));
    WriteDummyImage(dir + "/" + v.image_path);
    if (!test) {
      CreateDirectories(dir + "/images_test");
      WriteDummyImage(dir + "/images_test/" + v.name + ".png");
    }
    s.views.push_back(v);
  }
  ApplyHoldSplit(&s, 4);
  return s;
}

void ExpectSameCameras(const Scene& a, const Scene& b, double tol) {
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t i = 0; i < a.views.size(); ++i) {
    const Camera& ca = a.views[i].camera;
    const Camera& cb = b.views[i].camera;
    EXPECT_EQ(a.views[i].name, b.views[i].name);
    EXPECT_EQ(a.views[i].role, b.views[i].role) << a.views[i].name;
    EXPECT_NEAR(ca.fx, cb.fx, tol);
    EXPECT_NEAR(ca.fy, cb.fy, tol);
    EXPECT_NEAR(ca.cx, cb.cx, tol);
    EXPECT_NEAR(ca.cy, cb.cy, tol);
    EXPECT_EQ(ca.width, cb.width);
    EXPECT_EQ(ca.height, cb.height);
    EXPECT_LT((ca.world_from_camera - cb.world_from_camera).cwiseAbs().maxCoeff(), tol)
        << a.views[i].name << "\n" << ca.world_from_camera << "\n" << cb.world_from_camera;
  }
}

TEST(SceneIo, BlurRfWithPosesBoundsRoundTrip) {
  const std::string dir = testing::MakeTempDir("blurrf_pb");
  Scene s = MakeBlurRfScene(dir);
  SceneWriteOptions wo;
  wo.transforms_json = false;
  WriteScenePoseFiles(dir, s, wo);
  EXPECT_EQ(DetectSceneFormat(dir), SceneFormat::kBlurRf);
  Scene r = ReadScene(dir);
  ExpectSameCameras(s, r, 1e-9);
  EXPECT_EQ(r.hold, 4);
  EXPECT_DOUBLE_EQ(r.near, 0.5);
  EXPECT_DOUBLE_EQ(r.far, 9.0);
  EXPECT_EQ(r.TestIndices(), (std::vector<int>{0, 4, 8}));
  for (const View& v : r.views) {
    if (v.role == ViewRole::kTrain) {
      EXPECT_EQ(fs::path(v.sharp_path).filename().string(), v.name + ".png");
      EXPECT_NE(v.image_path.find("/blur/"), std::string::npos);
    } else {
      EXPECT_TRUE(v.sharp_path.empty());
      EXPECT_NE(v.image_path.find("/nv/"), std::string::npos);
    }
  }
}

TEST(SceneIo, EveryFormatGivesTheSameCameras) {
  const std::string dir = testing::MakeTempDir("formats");
  Scene s = MakeBlurRfScene(dir);
  SceneWriteOptions wo;
  wo.colmap = true;
  WriteScenePoseFiles(dir, s, wo);
  SceneReadOptions ro;
  for (PoseSource src : {PoseSource::kPosesBounds, PoseSource::kTransformsJson, PoseSource::kColmap}) {
    ro.pose_source = src;
    Scene r = ReadScene(dir, ro);
    SCOPED_TRACE(PoseSourceName(src));
    ExpectSameCameras(s, r, 1e-9);
  }
  // transforms.json as a nerfstudio scene on its own.
  ro = {};
  ro.format = SceneFormat::kTransformsJson;
  ExpectSameCameras(s, ReadScene(dir, ro), 1e-9);
  // COLMAP text written from the binary model reads back identically.
  const std::string txt_dir = testing::MakeTempDir("formats_txt");
  CreateDirectories(txt_dir + "/images");
  for (const View& v : s.views) WriteDummyImage(txt_dir + "/images/" + v.name + ".png");
  wo = {};
  wo.poses_bounds = wo.transforms_json = false;
  wo.colmap = true;
  wo.colmap_binary = false;
  Scene t = s;
  WriteScenePoseFiles(txt_dir, t, wo);
  EXPECT_TRUE(fs::exists(txt_dir + "/sparse/0/images.txt"));
  EXPECT_EQ(DetectSceneFormat(txt_dir), SceneFormat::kColmap);
  ExpectSameCameras(s, ReadScene(txt_dir), 1e-9);
}

TEST(SceneIo, LlffLayoutWithFactorAndHold) {
  const std::string dir = testing::MakeTempDir("llff");
  Scene s = MakeBlurRfScene(testing::MakeTempDir("llff_src"));
  for (View& v : s.views) v.camera.width = 32, v.camera.height = 24, v.camera.fx = v.camera.fy = 29,
                          v.camera.cx = 16, v.camera.cy = 12;
  WritePosesBounds(dir + "/poses_bounds.npy", s);
  CreateDirectories(dir + "/images_2");
  for (const View& v : s.views) WriteDummyImage(dir + "/images_2/" + v.name + ".png");
  WriteFileAtomic(dir + "/llffhold", "4\n");
  SceneReadOptions ro;
  ro.factor = 2;
  ro.check_image_sizes = true;
  Scene r = ReadScene(dir, ro);
  EXPECT_EQ(DetectSceneFormat(dir), SceneFormat::kLlff);
  ASSERT_EQ(r.views.size(), 10u);
  EXPECT_EQ(r.hold, 4);
  EXPECT_EQ(r.views[0].role, ViewRole::kTest);
  EXPECT_EQ(r.views[1].role, ViewRole::kTrain);
  EXPECT_NEAR(r.views[3].camera.fx, 14.5, 1e-9);
  EXPECT_EQ(r.views[3].camera.width, 16);
  EXPECT_LT((r.views[3].camera.world_from_camera - s.views[3].camera.world_from_camera).norm(), 1e-9);
  // Without the factor the reader looks for images_1/ or images/ and says so.
  EXPECT_THROW(ReadScene(dir), FileError);
}

TEST(SceneIo, PosesBoundsMatchesTheLlffColumnConvention) {
  const std::string dir = testing::MakeTempDir("llff_cols");
  Scene s;
  s.name = "x";
  s.near = 1;
  s.far = 2;
  View v;
  v.name = "a";
  v.camera = MakeCamera(0);
  v.camera.world_from_camera.setIdentity();
  s.views = {v};
  WritePosesBounds(dir + "/pb.npy", s);
  at::Tensor t = ReadNpy(dir + "/pb.npy");
  ASSERT_EQ(t.size(1), 17);
  auto a = t.accessor<double, 2>();
  // OpenCV identity -> LLFF columns [down, right, backwards] = [y, x, -z].
  // Row r of the 3x5 matrix is a[0][5r .. 5r+4].
  EXPECT_EQ(a[0][0], 0); EXPECT_EQ(a[0][1], 1); EXPECT_EQ(a[0][2], 0);
  EXPECT_EQ(a[0][5], 1); EXPECT_EQ(a[0][6], 0); EXPECT_EQ(a[0][7], 0);
  EXPECT_EQ(a[0][10], 0); EXPECT_EQ(a[0][11], 0); EXPECT_EQ(a[0][12], -1);
  EXPECT_EQ(a[0][4], 12);    // h
  EXPECT_EQ(a[0][9], 16);    // w
  EXPECT_EQ(a[0][14], 14.5); // focal
  EXPECT_EQ(a[0][15], 1);
  EXPECT_EQ(a[0][16], 2);
}

TEST(SceneIo, RejectsMalformedInputNamingTheFile) {
  const std::string dir = testing::MakeTempDir("bad");
  Scene s = MakeBlurRfScene(dir);
  WriteHoldFile(dir, 4);
  // Wrong shape.
  WriteNpy(dir + "/poses_bounds.npy", at::zeros({10, 15}, at::kDouble));
  try {
    ReadScene(dir);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("poses_bounds.npy"), std::string::npos) << e.what();
  }
  // Non-finite value.
  WritePosesBounds(dir + "/poses_bounds.npy", s);
  at::Tensor t = ReadNpy(dir + "/poses_bounds.npy");
  t[2][3] = std::nan("");
  WriteNpy(dir + "/poses_bounds.npy", t);
  EXPECT_THROW(ReadScene(dir), FileError);
  // Row count mismatch.
  Scene fewer = s;
  fewer.views.resize(7);
  WritePosesBounds(dir + "/poses_bounds.npy", fewer);
  EXPECT_THROW(ReadScene(dir), FileError);
  // A blurry view on a test index.
  WritePosesBounds(dir + "/poses_bounds.npy", s);
  SceneReadOptions ro;
  ro.hold = 3;
  EXPECT_THROW(ReadScene(dir, ro), FileError);
  EXPECT_NO_THROW(ReadScene(dir));
  // transforms.json without frames.
  WriteFileAtomic(dir + "/transforms.json", "{\"frames\": []}");
  ro = {};
  ro.pose_source = PoseSource::kTransformsJson;
  EXPECT_THROW(ReadScene(dir, ro), FileError);
  WriteFileAtomic(dir + "/transforms.json",
                  "{\"w\":16,\"h\":12,\"fl_x\":10,\"frames\":[{\"file_path\":\"blur/img101.png\","
                  "\"transform_matrix\":[[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]}");
  EXPECT_THROW(ReadScene(dir, ro), FileError);
  // Missing folder and missing layout.
  EXPECT_THROW(ReadScene(dir + "/nope"), FileError);
  EXPECT_THROW(ReadScene(testing::MakeTempDir("empty")), FileError);
}

TEST(SceneIo, BlurRfWithoutPosesNeedsColmapUnlessAllowed) {
  const std::string dir = testing::MakeTempDir("noposes");
  MakeBlurRfScene(dir);
  WriteHoldFile(dir, 4);
  try {
    ReadScene(dir);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("wsnerf colmap"), std::string::npos);
  }
  SceneReadOptions ro;
  ro.require_poses = false;
  Scene r = ReadScene(dir, ro);
  EXPECT_EQ(r.views.size(), 10u);
  EXPECT_EQ(r.hold, 4);
  EXPECT_EQ(r.views[0].camera.width, 16);
}

TEST(SceneIo, MissingTestImagesAreAllowedOnlyAsAbsentNv) {
  const std::string dir = testing::MakeTempDir("no_nv");
  // Numeric stems (as the generator writes): poses_bounds.npy alone names the absent test views
  // by their index.
  Scene s = MakeBlurRfScene(dir, true);
  fs::remove_all(dir + "/nv");
  for (View& v : s.views) {
    if (v.role == ViewRole::kTest) v.image_path.clear();
  }
  WriteScenePoseFiles(dir, s);
  for (PoseSource src : {PoseSource::kPosesBounds, PoseSource::kTransformsJson}) {
    SceneReadOptions ro;
    ro.pose_source = src;
    Scene r = ReadScene(dir, ro);
    ASSERT_EQ(r.views.size(), 10u) << PoseSourceName(src);
    EXPECT_TRUE(r.views[4].image_path.empty());
    EXPECT_EQ(r.views[4].role, ViewRole::kTest);
    EXPECT_FALSE(r.views[5].image_path.empty());
    ExpectSameCameras(s, r, 1e-9);
  }
}

TEST(SceneIo, TransformsJsonPerFrameIntrinsicsAndBlenderFov) {
  const std::string dir = testing::MakeTempDir("tj");
  CreateDirectories(dir + "/images");
  WriteDummyImage(dir + "/images/a.png");
  WriteDummyImage(dir + "/images/b.png");
  WriteFileAtomic(dir + "/transforms.json", R"({
    "camera_angle_x": 1.0, "w": 16, "h": 12,
    "frames": [
      {"file_path": "./images/b", "transform_matrix": [[1,0,0,1],[0,1,0,2],[0,0,1,3],[0,0,0,1]]},
      {"file_path": "images/a.png", "fl_x": 20, "fl_y": 21, "cx": 7, "cy": 5,
       "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]})");
  SceneReadOptions ro;
  ro.hold = 0;
  Scene r = ReadScene(dir, ro);
  ASSERT_EQ(r.views.size(), 2u);
  EXPECT_EQ(r.views[0].name, "a");
  EXPECT_EQ(r.views[0].camera.fy, 21);
  EXPECT_NEAR(r.views[1].camera.fx, 8 / std::tan(0.5), 1e-9);
  EXPECT_EQ(r.views[1].camera.Center(), Eigen::Vector3d(1, 2, 3));
  // OpenGL -> OpenCV flips the y and z camera axes.
  EXPECT_EQ(r.views[1].camera.Rotation().col(1), Eigen::Vector3d(0, -1, 0));
}

TEST(SceneIo, RelativeFolderGivesPathsThatResolveAnywhere) {
  const std::string dir = testing::MakeTempDir("relative");
  Scene s = MakeBlurRfScene(dir);
  WriteScenePoseFiles(dir, s);
  const fs::path cwd = fs::current_path();
  fs::current_path(fs::path(dir).parent_path());
  Scene r = ReadScene(fs::path(dir).filename().string());
  fs::current_path("/");
  for (const View& v : r.views) {
    EXPECT_TRUE(fs::exists(r.ResolvePath(v.image_path))) << v.image_path;
    if (v.role == ViewRole::kTrain) {
      EXPECT_TRUE(fs::exists(r.ResolvePath(v.sharp_path))) << v.sharp_path;
    }
  }
  fs::current_path(cwd);
}

// Regressions (datasets/scene_io_fuzz.cc): transforms.json numbers out of double range escaped as
// nlohmann exceptions; a huge finite "w" was cast to int (undefined behaviour).
TEST(SceneIo, TransformsJsonHostileNumbersAreFileErrors) {
  const std::string dir = testing::MakeTempDir("tj_hostile");
  const std::string path = dir + "/transforms.json";
  const std::string frame =
      "\"frames\": [{\"file_path\": \"a.png\", \"transform_matrix\": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]";
  for (const std::string& w : {"11e1111111111111111111111111", "1e12", "-3", "8.5"}) {
    WriteFileAtomic(path, "{\"w\": " + w + ", \"h\": 6, \"fl_x\": 5, " + frame + "}");
    try {
      (void)ReadTransformsJson(path);
      ADD_FAILURE() << "w = " << w << " accepted";
    } catch (const FileError& e) {
      EXPECT_EQ(e.path(), path) << e.what();
    }
  }
  WriteFileAtomic(path, "{\"w\": 8, \"h\": 6, \"fl_x\": 5, \"llffhold\": 99999999999, " + frame + "}");
  EXPECT_THROW((void)ReadTransformsJson(path), FileError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
