#include "datasets/colmap_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

struct ModelInfo {
  int id;
  const char* name;
  int num_params;
};
// COLMAP's model ids (src/base/camera_models.h).
const ModelInfo kModels[] = {{0, "SIMPLE_PINHOLE", 3}, {1, "PINHOLE", 4},  {2, "SIMPLE_RADIAL", 4},
                             {3, "RADIAL", 5},         {4, "OPENCV", 8}};

const ModelInfo* FindModelById(int id) {
  for (const ModelInfo& m : kModels) if (m.id == id) return &m;
  return nullptr;
}
const ModelInfo* FindModelByName(const std::string& name) {
  for (const ModelInfo& m : kModels) if (name == m.name) return &m;
  return nullptr;
}

// Bounds-checked little-endian reader over a whole file.
class BinaryReader {
 public:
  BinaryReader(std::string path) : path_(std::move(path)), data_(ReadFileToString(path_)) {}
  template <typename T>
  T Read(const char* what) {
    WSNERF_FILE_CHECK(pos_ + sizeof(T) <= data_.size(), path_, "truncated while reading ", what,
                      " at byte ", pos_);
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string ReadCString(const char* what) {
    size_t end = data_.find('\0', pos_);
    WSNERF_FILE_CHECK(end != std::string::npos, path_, "truncated while reading ", what);
    std::string s = data_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return s;
  }
  size_t Remaining() const { return data_.size() - pos_; }
  bool AtEnd() const { return pos_ == data_.size(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string data_;
  size_t pos_ = 0;
};

double Finite(double v, const std::string& path, const char* what) {
  WSNERF_FILE_CHECK(std::isfinite(v), path, "non-finite ", what);
  return v;
}

void CheckCount(uint64_t count, size_t min_bytes_each, const BinaryReader& r, const char* what) {
  WSNERF_FILE_CHECK(min_bytes_each == 0 || count <= r.Remaining() / min_bytes_each, r.path(),
                    what, " count ", count, " exceeds the file size");
}

void CheckQuaternion(const Eigen::Quaterniond& q, const std::string& path, uint64_t id) {
  double n = q.norm();
  WSNERF_FILE_CHECK(std::isfinite(n) && std::abs(n - 1.0) < 1e-3, path, "image ", id,
                    ": quaternion is not unit (norm ", n, ")");
}

template <typename Map>
void ReadCamerasBin(const std::string& path, Map* cameras) {
  BinaryReader r(path);
  uint64_t n = r.Read<uint64_t>("number of cameras");
  CheckCount(n, 24, r, "camera");
  for (uint64_t i = 0; i < n; ++i) {
    ColmapCamera c;
    c.camera_id = r.Read<uint32_t>("camera_id");
    int model_id = r.Read<int32_t>("model_id");
    const ModelInfo* m = FindModelById(model_id);
    WSNERF_FILE_CHECK(m != nullptr, path, "camera ", c.camera_id, ": unsupported model id ", model_id,
                      " (supported: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV)");
    c.model = m->name;
    c.width = r.Read<uint64_t>("width");
    c.height = r.Read<uint64_t>("height");
    WSNERF_FILE_CHECK(c.width > 0 && c.height > 0 && c.width < (1u << 20) && c.height < (1u << 20),
                      path, "camera ", c.camera_id, ": bad size ", c.width, "x", c.height);
    for (int k = 0; k < m->num_params; ++k) c.params.push_back(Finite(r.Read<double>("params"), path, "camera parameter"));
    WSNERF_FILE_CHECK(cameras->count(c.camera_id) == 0, path, "duplicate camera_id ", c.camera_id);
    (*cameras)[c.camera_id] = c;
  }
  WSNERF_FILE_CHECK(r.AtEnd(), path, "trailing bytes after the cameras");
}

void ReadImagesBin(const std::string& path, std::map<uint32_t, ColmapImage>* images) {
  BinaryReader r(path);
  uint64_t n = r.Read<uint64_t>("number of images");
  CheckCount(n, 64 + 2 + 8, r, "image");
  for (uint64_t i = 0; i < n; ++i) {
    ColmapImage im;
    im.image_id = r.Read<uint32_t>("image_id");
    double q[4], t[3];
    for (double& v : q) v = Finite(r.Read<double>("qvec"), path, "quaternion");
    for (double& v : t) v = Finite(r.Read<double>("tvec"), path, "translation");
    im.camera_from_world_q = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    CheckQuaternion(im.camera_from_world_q, path, im.image_id);
    im.camera_from_world_q.normalize();
    im.camera_from_world_t = Eigen::Vector3d(t[0], t[1], t[2]);
    im.camera_id = r.Read<uint32_t>("camera_id");
    im.name = r.ReadCString("image name");
    WSNERF_FILE_CHECK(!im.name.empty(), path, "image ", im.image_id, ": empty name");
    uint64_t np = r.Read<uint64_t>("num_points2D");
    CheckCount(np, 24, r, "points2D");
    im.points2d.reserve(np);
    im.point3d_ids.reserve(np);
    for (uint64_t k = 0; k < np; ++k) {
      double x = r.Read<double>("x"), y = r.Read<double>("y");
      im.points2d.emplace_back(x, y);
      im.point3d_ids.push_back(r.Read<int64_t>("point3D_id"));
    }
    WSNERF_FILE_CHECK(images->count(im.image_id) == 0, path, "duplicate image_id ", im.image_id);
    (*images)[im.image_id] = std::move(im);
  }
  WSNERF_FILE_CHECK(r.AtEnd(), path, "trailing bytes after the images");
}

void ReadPointsBin(const std::string& path, std::map<uint64_t, ColmapPoint3D>* points) {
  BinaryReader r(path);
  uint64_t n = r.Read<uint64_t>("number of points");
  CheckCount(n, 43 + 8, r, "point");
  for (uint64_t i = 0; i < n; ++i) {
    ColmapPoint3D p;
    p.point3d_id = r.Read<uint64_t>("point3D_id");
    for (int k = 0; k < 3; ++k) p.xyz[k] = Finite(r.Read<double>("xyz"), path, "point coordinate");
    for (int k = 0; k < 3; ++k) p.rgb[k] = r.Read<uint8_t>("rgb");
    p.error = r.Read<double>("error");
    uint64_t len = r.Read<uint64_t>("track_length");
    CheckCount(len, 8, r, "track");
    for (uint64_t k = 0; k < len; ++k) {
      uint32_t image_id = r.Read<uint32_t>("track image_id");
      uint32_t idx = r.Read<uint32_t>("track point2D_idx");
      p.track.emplace_back(image_id, idx);
    }
    WSNERF_FILE_CHECK(points->count(p.point3d_id) == 0, path, "duplicate point3D_id ", p.point3d_id);
    (*points)[p.point3d_id] = std::move(p);
  }
  WSNERF_FILE_CHECK(r.AtEnd(), path, "trailing bytes after the points");
}

// Text files: '#' comments, whitespace-separated fields.
std::vector<std::string> DataLines(const std::string& path) {
  std::istringstream in(ReadFileToString(path));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') {
      // COLMAP writes an empty POINTS2D line for images without keypoints: keep blank lines only
      // inside images.txt, handled by the caller through ReadLinesRaw.
      continue;
    }
    lines.push_back(line);
  }
  return lines;
}

template <typename T>
T ParseField(std::istringstream& in, const std::string& path, size_t line, const char* what) {
  T v;
  in >> v;
  WSNERF_FILE_CHECK(!in.fail(), path, "line ", line, ": cannot parse ", what);
  return v;
}

void ReadCamerasTxt(const std::string& path, std::map<uint32_t, ColmapCamera>* cameras) {
  size_t line_no = 0;
  for (const std::string& line : DataLines(path)) {
    ++line_no;
    std::istringstream in(line);
    ColmapCamera c;
    c.camera_id = ParseField<uint32_t>(in, path, line_no, "CAMERA_ID");
    c.model = ParseField<std::string>(in, path, line_no, "MODEL");
    const ModelInfo* m = FindModelByName(c.model);
    WSNERF_FILE_CHECK(m != nullptr, path, "camera ", c.camera_id, ": unsupported model ", c.model);
    c.width = ParseField<uint64_t>(in, path, line_no, "WIDTH");
    c.height = ParseField<uint64_t>(in, path, line_no, "HEIGHT");
    WSNERF_FILE_CHECK(c.width > 0 && c.height > 0, path, "camera ", c.camera_id, ": bad size");
    for (int k = 0; k < m->num_params; ++k) {
      c.params.push_back(Finite(ParseField<double>(in, path, line_no, "PARAMS"), path, "parameter"));
    }
    WSNERF_FILE_CHECK(cameras->count(c.camera_id) == 0, path, "duplicate camera_id ", c.camera_id);
    (*cameras)[c.camera_id] = c;
  }
}

void ReadImagesTxt(const std::string& path, std::map<uint32_t, ColmapImage>* images) {
  // Two lines per image; the second (points) may be empty, so comments are skipped but empty
  // lines after an image line are kept.
  std::istringstream all(ReadFileToString(path));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(all, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty() && line[0] == '#') continue;
    lines.push_back(line);
  }
  while (!lines.empty() && lines.back().find_first_not_of(" \t") == std::string::npos) lines.pop_back();
  for (size_t i = 0; i < lines.size(); i += 2) {
    std::istringstream in(lines[i]);
    size_t line_no = i + 1;
    ColmapImage im;
    im.image_id = ParseField<uint32_t>(in, path, line_no, "IMAGE_ID");
    double q[4], t[3];
    for (double& v : q) v = Finite(ParseField<double>(in, path, line_no, "Q"), path, "quaternion");
    for (double& v : t) v = Finite(ParseField<double>(in, path, line_no, "T"), path, "translation");
    im.camera_from_world_q = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    CheckQuaternion(im.camera_from_world_q, path, im.image_id);
    im.camera_from_world_q.normalize();
    im.camera_from_world_t = Eigen::Vector3d(t[0], t[1], t[2]);
    im.camera_id = ParseField<uint32_t>(in, path, line_no, "CAMERA_ID");
    im.name = ParseField<std::string>(in, path, line_no, "NAME");
    if (i + 1 < lines.size()) {
      std::istringstream pts(lines[i + 1]);
      double x, y;
      int64_t id;
      while (pts >> x >> y >> id) {
        im.points2d.emplace_back(x, y);
        im.point3d_ids.push_back(id);
      }
      WSNERF_FILE_CHECK(pts.eof(), path, "line ", line_no + 1, ": malformed POINTS2D");
    }
    WSNERF_FILE_CHECK(images->count(im.image_id) == 0, path, "duplicate image_id ", im.image_id);
    (*images)[im.image_id] = std::move(im);
  }
}

void ReadPointsTxt(const std::string& path, std::map<uint64_t, ColmapPoint3D>* points) {
  size_t line_no = 0;
  for (const std::string& line : DataLines(path)) {
    ++line_no;
    std::istringstream in(line);
    ColmapPoint3D p;
    p.point3d_id = ParseField<uint64_t>(in, path, line_no, "POINT3D_ID");
    for (int k = 0; k < 3; ++k) p.xyz[k] = Finite(ParseField<double>(in, path, line_no, "XYZ"), path, "xyz");
    for (int k = 0; k < 3; ++k) {
      int c = ParseField<int>(in, path, line_no, "RGB");
      WSNERF_FILE_CHECK(c >= 0 && c <= 255, path, "line ", line_no, ": RGB out of range");
      p.rgb[k] = static_cast<uint8_t>(c);
    }
    p.error = ParseField<double>(in, path, line_no, "ERROR");
    uint32_t image_id, idx;
    while (in >> image_id >> idx) p.track.emplace_back(image_id, idx);
    WSNERF_FILE_CHECK(points->count(p.point3d_id) == 0, path, "duplicate point3D_id ", p.point3d_id);
    (*points)[p.point3d_id] = std::move(p);
  }
}

template <typename T>
void Put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

// --- Writers: COLMAP's own file layouts, so that its tools read what we write. Every camera
// is checked before any file is written.
void CheckCamerasToWrite(const ColmapModel& model) {
  for (const auto& [id, c] : model.cameras) {
    const ModelInfo* m = FindModelByName(c.model);
    WSNERF_USER_CHECK(m != nullptr, "COLMAP writer: unsupported camera model ", c.model);
    WSNERF_USER_CHECK(static_cast<int>(c.params.size()) == m->num_params, "COLMAP writer: camera ",
                      id, " has ", c.params.size(), " parameters, ", c.model, " needs ",
                      m->num_params);
  }
}

std::string CamerasBin(const ColmapModel& model) {
  std::string cams;
  Put<uint64_t>(&cams, model.cameras.size());
  for (const auto& [id, c] : model.cameras) {
    Put<uint32_t>(&cams, id);
    Put<int32_t>(&cams, FindModelByName(c.model)->id);
    Put<uint64_t>(&cams, c.width);
    Put<uint64_t>(&cams, c.height);
    for (double p : c.params) Put<double>(&cams, p);
  }
  return cams;
}

std::string ImagesBin(const ColmapModel& model) {
  std::string ims;
  Put<uint64_t>(&ims, model.images.size());
  for (const auto& [id, im] : model.images) {
    Put<uint32_t>(&ims, id);
    const Eigen::Quaterniond& q = im.camera_from_world_q;
    for (double v : {q.w(), q.x(), q.y(), q.z()}) Put<double>(&ims, v);
    for (int k = 0; k < 3; ++k) Put<double>(&ims, im.camera_from_world_t[k]);
    Put<uint32_t>(&ims, im.camera_id);
    ims.append(im.name);
    ims.push_back('\0');
    Put<uint64_t>(&ims, im.points2d.size());
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      Put<double>(&ims, im.points2d[k].x());
      Put<double>(&ims, im.points2d[k].y());
      Put<int64_t>(&ims, k < im.point3d_ids.size() ? im.point3d_ids[k] : -1);
    }
  }
  return ims;
}

std::string PointsBin(const ColmapModel& model) {
  std::string pts;
  Put<uint64_t>(&pts, model.points3d.size());
  for (const auto& [id, p] : model.points3d) {
    Put<uint64_t>(&pts, id);
    for (int k = 0; k < 3; ++k) Put<double>(&pts, p.xyz[k]);
    for (int k = 0; k < 3; ++k) Put<uint8_t>(&pts, p.rgb[k]);
    Put<double>(&pts, p.error);
    Put<uint64_t>(&pts, p.track.size());
    for (const auto& [image_id, idx] : p.track) {
      Put<uint32_t>(&pts, image_id);
      Put<uint32_t>(&pts, idx);
    }
  }
  return pts;
}

// 17 significant digits: a text model reads back to the same doubles as a binary one.
std::string CamerasTxt(const ColmapModel& model) {
  std::ostringstream cams;
  cams << std::setprecision(17);
  cams << "# Camera list with one line of data per camera:\n"
       << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
       << "# Number of cameras: " << model.cameras.size() << "\n";
  for (const auto& [id, c] : model.cameras) {
    cams << id << " " << c.model << " " << c.width << " " << c.height;
    for (double p : c.params) cams << " " << p;
    cams << "\n";
  }
  return cams.str();
}

std::string ImagesTxt(const ColmapModel& model) {
  std::ostringstream ims;
  ims << std::setprecision(17);
  ims << "# Image list with two lines of data per image:\n"
      << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      << "# Number of images: " << model.images.size() << "\n";
  for (const auto& [id, im] : model.images) {
    const Eigen::Quaterniond& q = im.camera_from_world_q;
    ims << id << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << " "
        << im.camera_from_world_t.x() << " " << im.camera_from_world_t.y() << " "
        << im.camera_from_world_t.z() << " " << im.camera_id << " " << im.name << "\n";
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      if (k) ims << " ";
      ims << im.points2d[k].x() << " " << im.points2d[k].y() << " "
          << (k < im.point3d_ids.size() ? im.point3d_ids[k] : -1);
    }
    ims << "\n";
  }
  return ims.str();
}

std::string PointsTxt(const ColmapModel& model) {
  std::ostringstream pts;
  pts << std::setprecision(17);
  pts << "# 3D point list with one line of data per point:\n"
      << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      << "# Number of points: " << model.points3d.size() << "\n";
  for (const auto& [id, p] : model.points3d) {
    pts << id << " " << p.xyz.x() << " " << p.xyz.y() << " " << p.xyz.z() << " " << int(p.rgb[0])
        << " " << int(p.rgb[1]) << " " << int(p.rgb[2]) << " " << p.error;
    for (const auto& [image_id, idx] : p.track) pts << " " << image_id << " " << idx;
    pts << "\n";
  }
  return pts.str();
}

}  // namespace

ColmapModel ReadColmapModel(const std::string& dir) {
  ColmapModel model;
  const bool bin = fs::exists(fs::path(dir) / "cameras.bin");
  const bool txt = fs::exists(fs::path(dir) / "cameras.txt");
  WSNERF_FILE_CHECK(bin || txt, dir, "no COLMAP model (cameras.bin or cameras.txt) in this folder");
  const std::string ext = bin ? ".bin" : ".txt";
  const std::string cams = dir + "/cameras" + ext, ims = dir + "/images" + ext,
                    pts = dir + "/points3D" + ext;
  WSNERF_FILE_CHECK(fs::exists(ims), ims, "missing (the model needs images", ext, ")");
  if (bin) {
    ReadCamerasBin(cams, &model.cameras);
    ReadImagesBin(ims, &model.images);
    if (fs::exists(pts)) ReadPointsBin(pts, &model.points3d);
  } else {
    ReadCamerasTxt(cams, &model.cameras);
    ReadImagesTxt(ims, &model.images);
    if (fs::exists(pts)) ReadPointsTxt(pts, &model.points3d);
  }
  std::set<std::string> names;
  for (const auto& [id, im] : model.images) {
    WSNERF_FILE_CHECK(model.cameras.count(im.camera_id) != 0, ims, "image ", id, " (", im.name,
                      ") refers to missing camera ", im.camera_id);
    WSNERF_FILE_CHECK(names.insert(im.name).second, ims, "duplicate image name ", im.name);
  }
  for (const auto& [id, p] : model.points3d) {
    for (const auto& [image_id, idx] : p.track) {
      auto it = model.images.find(image_id);
      WSNERF_FILE_CHECK(it != model.images.end(), pts, "point ", id, " refers to missing image ", image_id);
      WSNERF_FILE_CHECK(idx < it->second.points2d.size(), pts, "point ", id,
                        " refers to keypoint ", idx, " beyond image ", image_id, "'s ",
                        it->second.points2d.size());
    }
  }
  return model;
}

void WriteColmapModel(const std::string& dir, const ColmapModel& model, bool binary) {
  CreateDirectories(dir);
  CheckCamerasToWrite(model);
  if (binary) {
    WriteFileAtomic(dir + "/cameras.bin", CamerasBin(model));
    WriteFileAtomic(dir + "/images.bin", ImagesBin(model));
    WriteFileAtomic(dir + "/points3D.bin", PointsBin(model));
  } else {
    WriteFileAtomic(dir + "/cameras.txt", CamerasTxt(model));
    WriteFileAtomic(dir + "/images.txt", ImagesTxt(model));
    WriteFileAtomic(dir + "/points3D.txt", PointsTxt(model));
  }
}

Camera ColmapImageCamera(const ColmapModel& model, const ColmapImage& image) {
  const ColmapCamera& c = model.cameras.at(image.camera_id);
  Camera cam;
  cam.width = static_cast<int>(c.width);
  cam.height = static_cast<int>(c.height);
  const std::vector<double>& p = c.params;
  if (c.model == "SIMPLE_PINHOLE") {
    cam.fx = cam.fy = p[0]; cam.cx = p[1]; cam.cy = p[2];
  } else if (c.model == "PINHOLE") {
    cam.fx = p[0]; cam.fy = p[1]; cam.cx = p[2]; cam.cy = p[3];
  } else if (c.model == "SIMPLE_RADIAL") {
    cam.fx = cam.fy = p[0]; cam.cx = p[1]; cam.cy = p[2]; cam.distortion.k1 = p[3];
  } else if (c.model == "RADIAL") {
    cam.fx = cam.fy = p[0]; cam.cx = p[1]; cam.cy = p[2];
    cam.distortion.k1 = p[3]; cam.distortion.k2 = p[4];
  } else if (c.model == "OPENCV") {
    cam.fx = p[0]; cam.fy = p[1]; cam.cx = p[2]; cam.cy = p[3];
    cam.distortion.k1 = p[4]; cam.distortion.k2 = p[5]; cam.distortion.p1 = p[6]; cam.distortion.p2 = p[7];
  } else {
    throw UserError("COLMAP camera " + std::to_string(c.camera_id) + ": unsupported model " + c.model);
  }
  cam.world_from_camera = WorldFromCameraFromColmap(image.camera_from_world_q, image.camera_from_world_t);
  return cam;
}

ColmapCamera ColmapCameraFromCamera(const Camera& camera, uint32_t camera_id) {
  ColmapCamera c;
  c.camera_id = camera_id;
  c.width = static_cast<uint64_t>(camera.width);
  c.height = static_cast<uint64_t>(camera.height);
  const Distortion& d = camera.distortion;
  if (d.IsZero()) {
    c.model = "PINHOLE";
    c.params = {camera.fx, camera.fy, camera.cx, camera.cy};
  } else {
    WSNERF_USER_CHECK(d.k3 == 0, "COLMAP writer: k3 distortion cannot be stored in OPENCV");
    c.model = "OPENCV";
    c.params = {camera.fx, camera.fy, camera.cx, camera.cy, d.k1, d.k2, d.p1, d.p2};
  }
  return c;
}

void ColmapPoseFromCamera(const Camera& camera, Eigen::Quaterniond* q, Eigen::Vector3d* t) {
  Eigen::Matrix4d camera_from_world = camera.world_from_camera.inverse();
  Eigen::Matrix3d r = camera_from_world.block<3, 3>(0, 0);
  *q = Eigen::Quaterniond(r);
  q->normalize();
  if (q->w() < 0) q->coeffs() *= -1;
  *t = camera_from_world.block<3, 1>(0, 3);
}

void ColmapDepthBounds(const ColmapModel& model, const std::vector<uint32_t>& image_ids,
                       std::vector<double>* near, std::vector<double>* far) {
  auto percentile = [](std::vector<double> v, double p) {
    std::sort(v.begin(), v.end());
    double idx = p / 100.0 * (v.size() - 1);
    size_t lo = static_cast<size_t>(std::floor(idx)), hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (v[hi] - v[lo]) * (idx - lo);
  };
  std::vector<double> all;
  std::vector<std::vector<double>> per(image_ids.size());
  for (size_t i = 0; i < image_ids.size(); ++i) {
    auto it = model.images.find(image_ids[i]);
    if (it == model.images.end()) continue;
    const ColmapImage& im = it->second;
    Eigen::Matrix3d r = im.camera_from_world_q.toRotationMatrix();
    for (int64_t pid : im.point3d_ids) {
      if (pid < 0) continue;
      auto p = model.points3d.find(static_cast<uint64_t>(pid));
      if (p == model.points3d.end()) continue;
      double z = (r * p->second.xyz + im.camera_from_world_t).z();
      if (z > 0 && std::isfinite(z)) {
        per[i].push_back(z);
        all.push_back(z);
      }
    }
  }
  double all_near = all.empty() ? 0.1 : std::max(1e-3, percentile(all, 0.1));
  double all_far = all.empty() ? 100.0 : std::max(all_near * 1.01, percentile(all, 99.9));
  near->assign(image_ids.size(), all_near);
  far->assign(image_ids.size(), all_far);
  for (size_t i = 0; i < image_ids.size(); ++i) {
    if (per[i].size() < 2) continue;
    (*near)[i] = std::max(1e-3, percentile(per[i], 0.1));
    (*far)[i] = std::max((*near)[i] * 1.01, percentile(per[i], 99.9));
  }
}

}  // namespace wsnerf
