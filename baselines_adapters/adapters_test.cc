// Unit tests of baselines_adapters/: every spec file parses and carries its paper's numbers, the
// templates fill as documented, and each exported layout is read back twice: by our own readers
// (datasets/scene_io, colmap_model) and by a small independent re-statement of what the official
// loader does with the folder (file listing and sort, hold rule, pose convention), written from
// the loader code cited in each <method>.json "loader" list.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <set>

#include "baselines_adapters/adapter.h"
#include "baselines_adapters/adapter_spec.h"
#include "baselines_adapters/layouts.h"
#include "core/atomic_file.h"
#include "core/image_io.h"
#include "core/npy.h"
#include "core/testing.h"
#include "datasets/colmap_model.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

const std::vector<std::string> kOfficial = {"bad-nerf", "bags",  "deblur-nerf", "deblurring-3dgs",
                                            "deepdeblurrf", "dp-nerf", "exblurf", "pdrf"};

// A forward-facing BlurRF scene of n views (hold 8) with random 24x16 images, poses on a
// jittered grid, and sharp GT of the training views in images_test/.
Scene MakeScene(const std::string& dir, int n, int hold) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Scene scene;
  scene.root = dir;
  scene.name = fs::path(dir).filename().string();
  scene.near = 0.5;
  scene.far = 6.0;
  scene.hold = hold;
  for (int i = 0; i < n; ++i) {
    View v;
    char name[8];
    std::snprintf(name, sizeof(name), "%03d", i);
    v.name = name;
    v.camera.width = 24;
    v.camera.height = 16;
    v.camera.fx = v.camera.fy = 30;
    v.camera.cx = 12;
    v.camera.cy = 8;
    Eigen::Matrix3d r = Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    v.camera.world_from_camera.block<3, 3>(0, 0) = r;
    v.camera.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(0.1 * (i % 6), 0.07 * (i / 6), 0.01 * i);
    scene.views.push_back(v);
  }
  ApplyHoldSplit(&scene, hold);
  for (View& v : scene.views) {
    const bool test = v.role == ViewRole::kTest;
    const std::string path = dir + (test ? "/nv/" : "/blur/") + v.name + ".png";
    CreateDirectories(fs::path(path).parent_path().string());
    Image im{at::rand({16, 24, 3}), ColorSpace::kSrgb};
    WriteImage(path, im);
    v.image_path = path;
    if (!test) {
      CreateDirectories(dir + "/images_test");
      WriteImage(dir + "/images_test/" + v.name + ".png", Image{at::rand({16, 24, 3}), ColorSpace::kSrgb});
    }
  }
  SceneWriteOptions write;
  WriteScenePoseFiles(dir, scene, write);
  return scene;
}

std::vector<std::string> SortedFiles(const std::string& dir, bool png_jpg_only) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    const auto ends = [&](const std::string& s) { return n.size() >= s.size() && n.compare(n.size() - s.size(), s.size(), s) == 0; };
    if (!png_jpg_only || ends("png") || ends("jpg") || ends("JPG")) names.push_back(n);
  }
  std::sort(names.begin(), names.end());  // Python's sorted() on ASCII names
  return names;
}

std::string Bytes(const std::string& path) { return ReadFileToString(path); }

void ExpectSamePose(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, const std::string& what) {
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-5) << what << "\n" << a << "\nvs\n" << b;
}

// The official LLFF loaders (Deblur-NeRF load_llff.py): rows reshaped to 3x5, rotation columns
// permuted as [poses[:,1:2], -poses[:,0:1], poses[:,2:]] -> OpenGL camera-to-world.
std::vector<Eigen::Matrix4d> LoaderPosesOpenGl(const std::string& npy, std::vector<double>* hwf = nullptr) {
  at::Tensor t = ReadNpy(npy).to(at::kDouble).contiguous();
  EXPECT_EQ(t.dim(), 2);
  EXPECT_EQ(t.size(1), 17);
  std::vector<Eigen::Matrix4d> out;
  const double* d = t.data_ptr<double>();
  for (int64_t i = 0; i < t.size(0); ++i) {
    const double* row = d + i * 17;
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r) {
      m(r, 0) = row[r * 5 + 1];
      m(r, 1) = -row[r * 5 + 0];
      m(r, 2) = row[r * 5 + 2];
      m(r, 3) = row[r * 5 + 3];
    }
    out.push_back(m);
    if (hwf != nullptr) *hwf = {row[4], row[9], row[14]};
  }
  return out;
}

TEST(AdapterSpecTest, EverySpecParsesAndCarriesItsPaperNumbers) {
  const std::vector<std::string> names = ListAdapterSpecs();
  for (const std::string& name : kOfficial) {
    ASSERT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  }
  EXPECT_NE(std::find(names.begin(), names.end(), "standin"), names.end());
  const Json paper = ReadJsonFile(std::string(WSNERF_SOURCE_DIR) + "/configs/paper_tables.json");
  for (const std::string& name : names) {
    const AdapterSpec spec = FindAdapterSpec(name);
    EXPECT_EQ(spec.name, name);
    EXPECT_FALSE(spec.loader.empty()) << name;
    EXPECT_FALSE(spec.environment.empty()) << name;
    // Whether it runs without CUDA is stated, with the file:line reasons when it does not.
    EXPECT_NE(spec.cpu, AdapterSpec::Cpu::kUnknown) << name;
    EXPECT_FALSE(spec.cpu_note.empty()) << name;
    if (name == "standin") continue;
    const bool cpu = name == "deblur-nerf" || name == "bad-nerf";
    EXPECT_EQ(spec.cpu == AdapterSpec::Cpu::kRuns, cpu) << name;
    if (cpu) {
      EXPECT_NE(spec.command[0].find("cpu_shim.py --device {device}"), std::string::npos) << name;
    } else {
      EXPECT_NE(spec.cpu_note.find(".py:"), std::string::npos) << name << ": " << spec.cpu_note;
    }
    EXPECT_EQ(spec.repository.rfind("https://github.com/", 0), 0u) << name;
    EXPECT_EQ(spec.checked_commit.size(), 40u) << name;
    ASSERT_TRUE(paper["table_results"].contains(spec.paper_row)) << name << ": " << spec.paper_row;
    EXPECT_EQ(spec.paper_numbers["values"], paper["table_results"][spec.paper_row]) << name;
  }
  EXPECT_THROW(FindAdapterSpec("no-such-method"), UserError);
  EXPECT_EQ(ExternalAdapterName("external:bags"), "bags");
  EXPECT_THROW(ExternalAdapterName("bags"), UserError);
  EXPECT_EQ(AdapterRepoEnvVar("deblurring-3dgs"), "WSNERF_REPO_DEBLURRING_3DGS");
}

TEST(AdapterSpecTest, TemplatesQuoteValuesAndNameUnknownPlaceholders) {
  const std::map<std::string, std::string> v = {{"python", "/opt/py env/bin/python"}, {"x", "a b"}};
  EXPECT_EQ(FillTemplate("{python} run.py {x!raw} { echo; }", v, true, "t"),
            "'/opt/py env/bin/python' run.py a b { echo; }");
  EXPECT_EQ(FillTemplate("p = {python}", v, false, "t"), "p = /opt/py env/bin/python");
  try {
    FillTemplate("{nope}", v, true, "spec.json: command[0]");
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("spec.json: command[0]: unknown placeholder {nope}"), std::string::npos);
  }
  EXPECT_EQ(FillRenderName("{index:03d}.png", 8, 1, "008", "t"), "008.png");
  EXPECT_EQ(FillRenderName("rgb_{test:03d}.png", 8, 1, "008", "t"), "rgb_001.png");
  EXPECT_EQ(FillRenderName("{test:05d}.png", 16, 2, "x", "t"), "00002.png");
  EXPECT_EQ(FillRenderName("{name}.png", 16, 2, "x", "t"), "x.png");
  EXPECT_THROW(FillRenderName("{frame}.png", 1, 1, "x", "t"), UserError);
}

class LayoutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("adapter_layouts");
    scene_ = ReadScene((MakeScene(dir_ + "/scene", 34, 8), dir_ + "/scene"));
  }
  void TearDown() override { fs::remove_all(dir_); }
  ExportManifest Export(AdapterLayout layout, const std::string& sub) {
    ExportOptions o;
    o.layout = layout;
    o.frustum_points = 500;
    return ExportSceneLayout(scene_, dir_ + "/" + sub, o);
  }
  std::string dir_;
  Scene scene_;
};

TEST_F(LayoutTest, DeblurNerfLlffLayout) {
  const ExportManifest m = Export(AdapterLayout::kLlff, "llff");
  const std::string d = dir_ + "/llff";
  // Our reader.
  const Scene back = ReadScene(d);
  ASSERT_EQ(back.views.size(), scene_.views.size());
  EXPECT_EQ(back.hold, 8);
  for (size_t i = 0; i < back.views.size(); ++i) {
    ExpectSamePose(back.views[i].camera.world_from_camera, scene_.views[i].camera.world_from_camera, back.views[i].name);
    EXPECT_EQ(back.views[i].role, scene_.views[i].role);
    EXPECT_DOUBLE_EQ(back.views[i].camera.fx, 30);
    EXPECT_EQ(Bytes(scene_.ResolvePath(scene_.views[i].image_path)), Bytes(back.views[i].image_path));
  }
  // The loader: images_1/ sorted, png/jpg/JPG, count == rows; i_test = arange(N)[::llffhold].
  const std::vector<std::string> files = SortedFiles(d + "/images_1", true);
  std::vector<double> hwf;
  const std::vector<Eigen::Matrix4d> poses = LoaderPosesOpenGl(d + "/poses_bounds.npy", &hwf);
  ASSERT_EQ(files.size(), poses.size());
  EXPECT_EQ(hwf, (std::vector<double>{16, 24, 30}));
  for (size_t i = 0; i < files.size(); ++i) {
    const bool loader_test = i % 8 == 0;
    EXPECT_EQ(loader_test, scene_.views[i].role == ViewRole::kTest) << files[i];
    EXPECT_EQ(loader_test, m.views[i].test >= 0);
    ExpectSamePose(poses[i], OpenGlFromOpenCv(scene_.views[i].camera.world_from_camera), files[i]);
  }
  EXPECT_EQ(SortedFiles(d + "/images", true), files);  // what _minify would copy from
  EXPECT_EQ(ReadFileToString(d + "/llffhold"), "8\n");
}

TEST_F(LayoutTest, BadNerfLayout) {
  Export(AdapterLayout::kLlffBadNerf, "bad");
  const std::string d = dir_ + "/bad";
  const std::vector<int> train = scene_.TrainIndices();
  // Our reader of the pose file: the training views' poses, in order.
  const PosesBoundsFile pb = ReadPosesBounds(d + "/poses_bounds.npy");
  ASSERT_EQ(pb.cameras.size(), train.size());
  for (size_t k = 0; k < train.size(); ++k)
    ExpectSamePose(pb.cameras[k].world_from_camera, scene_.views[train[k]].camera.world_from_camera, "train");
  // The loader: images/ blurry only; images_1/ all, novel views at arange(0, N, llffhold);
  // images_test/ one sharp GT per training view; novel poses start from arange(0, N_train, hold-1).
  const std::vector<std::string> images = SortedFiles(d + "/images", true);
  const std::vector<std::string> all = SortedFiles(d + "/images_1", true);
  const std::vector<std::string> sharp = SortedFiles(d + "/images_test", true);
  EXPECT_EQ(images.size(), train.size());
  EXPECT_EQ(all.size(), scene_.views.size());
  ASSERT_EQ(sharp.size(), train.size());
  std::vector<std::string> loader_train;
  int novel = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    if (i % 8 == 0) {
      ++novel;
      EXPECT_EQ(Bytes(d + "/images_1/" + all[i]), Bytes(scene_.ResolvePath(scene_.views[i].image_path)));
    } else {
      loader_train.push_back(all[i]);
    }
  }
  EXPECT_EQ(loader_train, images);
  EXPECT_EQ(novel, static_cast<int>(scene_.TestIndices().size()));
  int init = 0;
  for (size_t i = 0; i < train.size(); i += 7) ++init;
  EXPECT_EQ(init, novel);
  for (size_t k = 0; k < train.size(); ++k)
    EXPECT_EQ(Bytes(d + "/images_test/" + sharp[k]), Bytes(scene_.views[train[k]].sharp_path));
  // A split whose novel-view initialisation does not match is refused at export.
  const std::string odd = dir_ + "/odd";
  const Scene nine = ReadScene((MakeScene(odd, 9, 8), odd));
  ExportOptions o;
  o.layout = AdapterLayout::kLlffBadNerf;
  try {
    ExportSceneLayout(nine, dir_ + "/odd_out", o);
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("BAD-NeRF would start 1 novel-view poses"), std::string::npos) << e.what();
  }
}

TEST_F(LayoutTest, GaussianSplattingColmapLayout) {
  const ExportManifest m = Export(AdapterLayout::kColmap, "colmap");
  const std::string d = dir_ + "/colmap";
  EXPECT_EQ(m.points_source, "frustum-samples");
  // Our reader.
  const Scene back = ReadScene(d);
  ASSERT_EQ(back.views.size(), scene_.views.size());
  EXPECT_EQ(back.hold, 8);
  for (size_t i = 0; i < back.views.size(); ++i) {
    ExpectSamePose(back.views[i].camera.world_from_camera, scene_.views[i].camera.world_from_camera, back.views[i].name);
    EXPECT_EQ(back.views[i].role, scene_.views[i].role);
  }
  // The loader (Deblurring-3DGS scene/__init__.py, dataset_readers.py): the first file whose
  // name starts with "hold" gives llffhold; PINHOLE cameras; images/<basename>; sorted by name
  // without extension; test = idx % llffhold == 0; points3D present.
  int hold = -1;
  for (const std::string& f : SortedFiles(d, false))
    if (f.rfind("hold", 0) == 0) {
      hold = std::stoi(f.substr(f.find('=') + 1));
      break;
    }
  EXPECT_EQ(hold, 8);
  const ColmapModel model = ReadColmapModel(d + "/sparse/0");
  for (const auto& [id, cam] : model.cameras) EXPECT_EQ(cam.model, "PINHOLE");
  std::vector<std::pair<std::string, const ColmapImage*>> sorted;
  for (const auto& [id, im] : model.images) {
    EXPECT_TRUE(fs::exists(d + "/images/" + fs::path(im.name).filename().string())) << im.name;
    sorted.push_back({fs::path(im.name).stem().string(), &im});
  }
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  ASSERT_EQ(sorted.size(), scene_.views.size());
  for (size_t i = 0; i < sorted.size(); ++i) {
    EXPECT_EQ(i % 8 == 0, scene_.views[i].role == ViewRole::kTest);
    // COLMAP's qvec/tvec are world-to-camera in OpenCV axes.
    const Eigen::Matrix4d w2c = scene_.views[i].camera.world_from_camera.inverse();
    EXPECT_LT((sorted[i].second->camera_from_world_q.toRotationMatrix() - w2c.block<3, 3>(0, 0)).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((sorted[i].second->camera_from_world_t - w2c.block<3, 1>(0, 3)).cwiseAbs().maxCoeff(), 1e-9);
  }
  ASSERT_GE(model.points3d.size(), 100u);
  for (const auto& [id, p] : model.points3d) EXPECT_TRUE(p.xyz.allFinite());
  // Lens distortion cannot be stored for these readers.
  Scene distorted = scene_;
  distorted.views[3].camera.distortion.k1 = 0.01;
  ExportOptions o;
  o.layout = AdapterLayout::kColmap;
  try {
    ExportSceneLayout(distorted, dir_ + "/dist_out", o);
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("view '003' has lens distortion"), std::string::npos) << e.what();
  }
}

TEST_F(LayoutTest, DeepDeblurRfBlurRfLayout) {
  Export(AdapterLayout::kBlurRf, "blurrf");
  const std::string d = dir_ + "/blurrf";
  const Scene back = ReadScene(d);
  ASSERT_EQ(back.views.size(), scene_.views.size());
  for (size_t i = 0; i < back.views.size(); ++i) {
    ExpectSamePose(back.views[i].camera.world_from_camera, scene_.views[i].camera.world_from_camera, back.views[i].name);
    EXPECT_EQ(back.views[i].role, scene_.views[i].role);
  }
  // ddrf.py: hold=<k> file; integer image names; sorted ids, i % hold == 0 are the nv/ views.
  EXPECT_TRUE(fs::exists(d + "/hold=8"));
  std::vector<std::pair<int, bool>> ids;  // (id, in nv/)
  for (const char* sub : {"blur", "nv"})
    for (const std::string& f : SortedFiles(d + "/" + sub, false)) {
      const std::string stem = fs::path(f).stem().string();
      ASSERT_EQ(stem.find_first_not_of("0123456789"), std::string::npos) << f;
      ids.push_back({std::stoi(stem), std::string(sub) == "nv"});
    }
  std::sort(ids.begin(), ids.end());
  ASSERT_EQ(ids.size(), scene_.views.size());
  for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(i % 8 == 0, ids[i].second) << ids[i].first;
}

TEST_F(LayoutTest, JobConfigHashesTheSpecAndRefusesUnknownVariables) {
  AdapterJob job;
  job.method = "external:standin";
  job.scene_dir = dir_ + "/scene";
  job.out_dir = dir_ + "/run";
  const Json config = ResolveAdapterConfig(job);
  EXPECT_EQ(config["method"], "external:standin");
  EXPECT_EQ(config["layout"], "blurrf");
  EXPECT_EQ(config["spec"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(config["variables"]["k"], "3");
  job.sets = {"k=2"};
  const Json changed = ResolveAdapterConfig(job);
  EXPECT_EQ(changed["variables"]["k"], "2");
  EXPECT_NE(AdapterConfigHash(changed), AdapterConfigHash(config));
  job.sets = {"nope=1"};
  try {
    ResolveAdapterConfig(job);
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown variable 'nope'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("has: k, standin_args"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(AdapterJobDone(job.out_dir, AdapterConfigHash(config)));
}

TEST_F(LayoutTest, RefusesANonEmptyFolderAndAScenesWithoutTestViews) {
  Export(AdapterLayout::kLlff, "twice");
  EXPECT_THROW(Export(AdapterLayout::kLlff, "twice"), UserError);
  Scene none = scene_;
  ApplyHoldSplit(&none, 0);
  none.hold = 0;
  ExportOptions o;
  EXPECT_THROW(ExportSceneLayout(none, dir_ + "/none", o), UserError);
}

}  // namespace
}  // namespace wsnerf
