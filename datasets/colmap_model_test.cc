#include "datasets/colmap_model.h"

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

ColmapModel MakeModel() {
  ColmapModel m;
  ColmapCamera c;
  c.camera_id = 1;
  c.model = "SIMPLE_PINHOLE";
  c.width = 64;
  c.height = 48;
  c.params = {55.5, 32, 24};
  m.cameras[1] = c;
  ColmapCamera c2 = c;
  c2.camera_id = 3;
  c2.model = "OPENCV";
  c2.params = {50, 51, 31, 23, 0.01, -0.002, 0.0003, 0.0001};
  m.cameras[3] = c2;
  for (uint32_t i = 1; i <= 3; ++i) {
    ColmapImage im;
    im.image_id = i * 10;
    im.camera_id = i == 2 ? 3 : 1;
    im.camera_from_world_q = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0, 1, 0.2).normalized()));
    im.camera_from_world_t = Eigen::Vector3d(0.1 * i, 0.2, -0.3);
    im.name = "view_" + std::to_string(i) + ".png";
    im.points2d = {{1.5, 2.5}, {10.25, 20.75}};
    im.point3d_ids = {7, -1};
    m.images[im.image_id] = im;
  }
  ColmapPoint3D p;
  p.point3d_id = 7;
  p.xyz = Eigen::Vector3d(0.5, -0.25, 3.0);
  p.rgb[0] = 10; p.rgb[1] = 200; p.rgb[2] = 30;
  p.error = 0.7;
  p.track = {{10, 0}, {20, 0}, {30, 0}};
  m.points3d[7] = p;
  return m;
}

void ExpectSame(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, c] : a.cameras) {
    const ColmapCamera& d = b.cameras.at(id);
    EXPECT_EQ(c.model, d.model);
    EXPECT_EQ(c.width, d.width);
    EXPECT_EQ(c.params, d.params);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, im] : a.images) {
    const ColmapImage& jm = b.images.at(id);
    EXPECT_EQ(im.name, jm.name);
    EXPECT_EQ(im.camera_id, jm.camera_id);
    EXPECT_NEAR((im.camera_from_world_q.coeffs() - jm.camera_from_world_q.coeffs()).norm(), 0, 1e-15);
    EXPECT_EQ(im.camera_from_world_t, jm.camera_from_world_t);
    EXPECT_EQ(im.points2d, jm.points2d);
    EXPECT_EQ(im.point3d_ids, jm.point3d_ids);
  }
  ASSERT_EQ(a.points3d.size(), b.points3d.size());
  const ColmapPoint3D& p = a.points3d.at(7);
  const ColmapPoint3D& q = b.points3d.at(7);
  EXPECT_EQ(p.xyz, q.xyz);
  EXPECT_EQ(p.track, q.track);
  EXPECT_EQ(p.rgb[1], q.rgb[1]);
}

TEST(ColmapModel, BinaryAndTextRoundTrip) {
  ColmapModel m = MakeModel();
  const std::string bin = testing::MakeTempDir("colmap_bin");
  const std::string txt = testing::MakeTempDir("colmap_txt");
  WriteColmapModel(bin, m, true);
  WriteColmapModel(txt, m, false);
  ExpectSame(m, ReadColmapModel(bin));
  ExpectSame(m, ReadColmapModel(txt));
}

// Independent of our writer: a text model typed by hand in COLMAP's documented format
// (cameras.txt: ID MODEL W H PARAMS; images.txt: ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then
// X Y POINT3D_ID triples; points3D.txt: ID X Y Z R G B ERROR then IMAGE_ID POINT2D_IDX pairs),
// as `colmap model_converter --output_type TXT` writes it, comments included.
TEST(ColmapModel, ReadsAHandWrittenTextModel) {
  const std::string dir = testing::MakeTempDir("colmap_hand");
  WriteFileAtomic(dir + "/cameras.txt",
                  "# Camera list with one line of data per camera:\n"
                  "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                  "# Number of cameras: 1\n"
                  "1 PINHOLE 600 400 520.5 521.25 300 200\n");
  WriteFileAtomic(dir + "/images.txt",
                  "# Image list with two lines of data per image:\n"
                  "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
                  "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
                  "# Number of images: 2, mean observations per image: 1.5\n"
                  "1 1 0 0 0 0.5 -0.25 2 1 000.png\n"
                  "100.5 50.25 3 7.5 8.5 -1\n"
                  "2 0.70710678118654757 0 0.70710678118654757 0 0 0 1 1 001.png\n"
                  "120 60 3\n");
  WriteFileAtomic(dir + "/points3D.txt",
                  "# 3D point list with one line of data per point:\n"
                  "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
                  "# Number of points: 1, mean track length: 2\n"
                  "3 0.25 -0.5 4 255 128 0 0.75 1 0 2 0\n");
  const ColmapModel m = ReadColmapModel(dir);
  ASSERT_EQ(m.cameras.size(), 1u);
  EXPECT_EQ(m.cameras.at(1).model, "PINHOLE");
  EXPECT_EQ(m.cameras.at(1).width, 600);
  EXPECT_EQ(m.cameras.at(1).params, (std::vector<double>{520.5, 521.25, 300, 200}));
  ASSERT_EQ(m.images.size(), 2u);
  const ColmapImage& a = m.images.at(1);
  EXPECT_EQ(a.name, "000.png");
  EXPECT_EQ(a.camera_from_world_t, Eigen::Vector3d(0.5, -0.25, 2));
  EXPECT_EQ(a.points2d.size(), 2u);
  EXPECT_EQ(a.point3d_ids, (std::vector<int64_t>{3, -1}));
  // Image 2: a 90 degree turn about y, t = (0, 0, 1); its camera centre is -R^T t = (1, 0, 0).
  const Camera c = ColmapImageCamera(m, m.images.at(2));
  EXPECT_NEAR(c.fx, 520.5, 0);
  // R_cw = Ry(90 deg), so world_from_camera = R_cw^T: camera z (forward) is world -x.
  EXPECT_NEAR(c.world_from_camera(0, 2), -1.0, 1e-12);
  EXPECT_NEAR(c.world_from_camera(2, 0), 1.0, 1e-12);
  EXPECT_LT((c.world_from_camera.block<3, 1>(0, 3) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  const ColmapPoint3D& p = m.points3d.at(3);
  EXPECT_EQ(p.xyz, Eigen::Vector3d(0.25, -0.5, 4));
  EXPECT_EQ(p.rgb[0], 255);
  EXPECT_EQ(p.rgb[1], 128);
  EXPECT_EQ(p.error, 0.75);
  ASSERT_EQ(p.track.size(), 2u);
  // The binary writer of this model reads back to the same (both readers agree on it).
  const std::string bin = testing::MakeTempDir("colmap_hand_bin");
  WriteColmapModel(bin, m, true);
  const ColmapModel b = ReadColmapModel(bin);
  EXPECT_EQ(b.cameras.at(1).params, m.cameras.at(1).params);
  EXPECT_EQ(b.images.at(2).camera_from_world_q.coeffs(), m.images.at(2).camera_from_world_q.coeffs());
  EXPECT_EQ(b.images.at(1).points2d, m.images.at(1).points2d);
  EXPECT_EQ(b.points3d.at(3).xyz, p.xyz);
  EXPECT_EQ(b.points3d.at(3).track, p.track);
}

TEST(ColmapModel, CamerasConvertBothWays) {
  ColmapModel m = MakeModel();
  Camera c = ColmapImageCamera(m, m.images.at(20));
  EXPECT_EQ(c.fx, 50);
  EXPECT_EQ(c.fy, 51);
  EXPECT_EQ(c.distortion.k1, 0.01);
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
  ColmapPoseFromCamera(c, &q, &t);
  EXPECT_NEAR(q.angularDistance(m.images.at(20).camera_from_world_q), 0, 1e-12);
  EXPECT_LT((t - m.images.at(20).camera_from_world_t).norm(), 1e-12);
  ColmapCamera back = ColmapCameraFromCamera(c, 3);
  EXPECT_EQ(back.model, "OPENCV");
  EXPECT_EQ(back.params, m.cameras.at(3).params);
}

TEST(ColmapModel, DepthBoundsFromPoints) {
  ColmapModel m = MakeModel();
  std::vector<double> near, far;
  ColmapDepthBounds(m, {10, 20, 30}, &near, &far);
  ASSERT_EQ(near.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_GT(near[i], 0);
    EXPECT_GT(far[i], near[i]);
  }
}

TEST(ColmapModel, RejectsTruncatedAndHostileFiles) {
  ColmapModel m = MakeModel();
  const std::string dir = testing::MakeTempDir("colmap_bad");
  WriteColmapModel(dir, m, true);
  std::string images = ReadFileToString(dir + "/images.bin");
  for (size_t cut : {size_t(3), size_t(20), images.size() / 2, images.size() - 1}) {
    WriteFileAtomic(dir + "/images.bin", images.substr(0, cut));
    EXPECT_THROW(ReadColmapModel(dir), FileError) << cut;
  }
  // A huge count must not allocate or hang.
  std::string hostile = images;
  uint64_t huge = ~uint64_t(0) / 2;
  hostile.replace(0, 8, reinterpret_cast<const char*>(&huge), 8);
  WriteFileAtomic(dir + "/images.bin", hostile);
  EXPECT_THROW(ReadColmapModel(dir), FileError);
  // Unknown camera model id.
  WriteColmapModel(dir, m, true);
  std::string cams = ReadFileToString(dir + "/cameras.bin");
  int32_t bad = 99;
  cams.replace(8 + 4, 4, reinterpret_cast<const char*>(&bad), 4);
  WriteFileAtomic(dir + "/cameras.bin", cams);
  EXPECT_THROW(ReadColmapModel(dir), FileError);
  // A point referring to a missing image (text).
  const std::string txt = testing::MakeTempDir("colmap_bad_txt");
  ColmapModel broken = m;
  broken.points3d[7].track.push_back({999, 0});
  WriteColmapModel(txt, broken, false);
  EXPECT_THROW(ReadColmapModel(txt), FileError);
  EXPECT_THROW(ReadColmapModel(testing::MakeTempDir("colmap_none")), FileError);
}

}  // namespace
}  // namespace wsnerf
