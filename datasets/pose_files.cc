// Pose files of a scene folder (datasets/scene_io.h): poses_bounds.npy (LLFF), transforms.json
// (nerfstudio / instant-ngp), a COLMAP model and the hold marker: read with validation, written
// atomically.
#include <cmath>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_config.h"
#include "core/npy.h"
#include "datasets/colmap_model.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

std::string RelativeTo(const std::string& path, const std::string& base) {
  fs::path p = fs::absolute(path).lexically_normal();
  fs::path b = fs::absolute(base).lexically_normal();
  fs::path rel = p.lexically_relative(b);
  return rel.empty() ? p.string() : rel.string();
}

Json PoseJson(const Eigen::Matrix4d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}));
  return rows;
}

double JsonNumber(const Json& j, const char* key, const std::string& path, const std::string& where) {
  auto it = j.find(key);
  WSNERF_FILE_CHECK(it != j.end(), path, where, ": missing '", key, "'");
  WSNERF_FILE_CHECK(it->is_number(), path, where, ": '", key, "' must be a number");
  double v = it->get<double>();
  WSNERF_FILE_CHECK(std::isfinite(v), path, where, ": '", key, "' is not finite");
  return v;
}

}  // namespace

// --- poses_bounds.npy -----------------------------------------------------------------------
PosesBoundsFile ReadPosesBounds(const std::string& path) {
  at::Tensor t = ReadNpy(path);
  WSNERF_FILE_CHECK(t.dim() == 2 && t.size(1) == 17, path, "expected shape (N, 17), got ",
                    t.sizes());
  WSNERF_FILE_CHECK(t.size(0) >= 1, path, "no rows");
  t = t.to(at::kDouble).contiguous();
  const double* d = t.data_ptr<double>();
  PosesBoundsFile out;
  for (int64_t i = 0; i < t.size(0); ++i) {
    const double* row = d + i * 17;
    for (int k = 0; k < 17; ++k) {
      WSNERF_FILE_CHECK(std::isfinite(row[k]), path, "row ", i, " column ", k, " is not finite");
    }
    Eigen::Matrix<double, 3, 4> llff;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) llff(r, c) = row[r * 5 + c];
    }
    double h = row[4], w = row[9], f = row[14];
    WSNERF_FILE_CHECK(IsRotation(llff.block<3, 3>(0, 0), 1e-4), path, "row ", i,
                      ": the 3x3 block is not a rotation");
    WSNERF_FILE_CHECK(h >= 1 && w >= 1 && f > 0 && std::abs(h - std::round(h)) < 1e-3 &&
                          std::abs(w - std::round(w)) < 1e-3,
                      path, "row ", i, ": bad hwf (", h, ", ", w, ", ", f, ")");
    double near = row[15], far = row[16];
    WSNERF_FILE_CHECK(near > 0 && far > near, path, "row ", i, ": bounds must satisfy 0 < near < far (",
                      near, ", ", far, ")");
    Camera c;
    c.width = static_cast<int>(std::lround(w));
    c.height = static_cast<int>(std::lround(h));
    c.fx = c.fy = f;
    c.cx = 0.5 * c.width;
    c.cy = 0.5 * c.height;
    Eigen::Matrix<double, 3, 4> ortho = llff;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(llff.block<3, 3>(0, 0), Eigen::ComputeFullU | Eigen::ComputeFullV);
    ortho.block<3, 3>(0, 0) = svd.matrixU() * svd.matrixV().transpose();  // re-orthonormalize float data
    c.world_from_camera = OpenCvFromLlff(ortho);
    out.cameras.push_back(c);
    out.near.push_back(near);
    out.far.push_back(far);
  }
  return out;
}

void WritePosesBounds(const std::string& path, const Scene& scene) {
  WSNERF_USER_CHECK(!scene.views.empty(), "poses_bounds writer: scene '", scene.name, "' has no views");
  at::Tensor t = at::zeros({static_cast<int64_t>(scene.views.size()), 17}, at::kDouble);
  double* d = t.data_ptr<double>();
  for (size_t i = 0; i < scene.views.size(); ++i) {
    const Camera& c = scene.views[i].camera;
    WSNERF_USER_CHECK(std::abs(c.fx - c.fy) <= 1e-2 * c.fx, "poses_bounds writer: view '",
                      scene.views[i].name, "' has fx=", c.fx, " != fy=", c.fy,
                      " (LLFF stores one focal length)");
    WSNERF_USER_CHECK(std::abs(c.cx - 0.5 * c.width) <= 1.0 && std::abs(c.cy - 0.5 * c.height) <= 1.0,
                      "poses_bounds writer: view '", scene.views[i].name,
                      "' has an off-centre principal point (LLFF cannot store it)");
    Eigen::Matrix<double, 3, 4> llff = LlffFromOpenCv(c.world_from_camera);
    double* row = d + i * 17;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 4; ++k) row[r * 5 + k] = llff(r, k);
    }
    row[4] = c.height;
    row[9] = c.width;
    row[14] = c.fx;
    row[15] = scene.near;
    row[16] = scene.far;
  }
  WriteNpy(path, t);
}

// --- transforms.json ------------------------------------------------------------------------
TransformsFile ReadTransformsJson(const std::string& path) {
  Json j = ReadJsonFile(path);
  WSNERF_FILE_CHECK(j.is_object(), path, "top level must be an object");
  auto frames_it = j.find("frames");
  WSNERF_FILE_CHECK(frames_it != j.end() && frames_it->is_array() && !frames_it->empty(), path,
                    "'frames' must be a non-empty array");
  TransformsFile out;
  if (j.contains("llffhold")) {
    WSNERF_FILE_CHECK(j["llffhold"].is_number_integer() && j["llffhold"].get<int64_t>() >= 0 &&
                          j["llffhold"].get<int64_t>() <= 1000000,
                      path, "'llffhold' must be a non-negative integer (at most 1000000)");
    out.llffhold = j["llffhold"].get<int>();
  }
  if (j.contains("wsnerf_near")) out.near = JsonNumber(j, "wsnerf_near", path, "top level");
  if (j.contains("wsnerf_far")) out.far = JsonNumber(j, "wsnerf_far", path, "top level");
  if (j.contains("wsnerf_test_gt")) {
    WSNERF_FILE_CHECK(j["wsnerf_test_gt"].is_boolean(), path, "'wsnerf_test_gt' must be a boolean");
    out.test_gt = j["wsnerf_test_gt"].get<bool>();
  }
  if (j.contains("camera_model")) {
    std::string model = j["camera_model"].is_string() ? j["camera_model"].get<std::string>() : "";
    WSNERF_FILE_CHECK(model == "OPENCV" || model == "PINHOLE" || model == "SIMPLE_PINHOLE", path,
                      "camera_model '", model, "' is not supported (OPENCV, PINHOLE)");
  }
  const auto& frames = *frames_it;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Json& f = frames[i];
    const std::string where = "frames[" + std::to_string(i) + "]";
    WSNERF_FILE_CHECK(f.is_object(), path, where, " must be an object");
    WSNERF_FILE_CHECK(f.contains("file_path") && f["file_path"].is_string(), path, where,
                      ": missing string 'file_path'");
    TransformsFrame frame;
    frame.file_path = f["file_path"].get<std::string>();
    if (frame.file_path.rfind("./", 0) == 0) frame.file_path = frame.file_path.substr(2);
    // Per-frame intrinsics override the global ones.
    auto get = [&](const char* key, double fallback, bool required) {
      if (f.contains(key)) return JsonNumber(f, key, path, where);
      if (j.contains(key)) return JsonNumber(j, key, path, "top level");
      WSNERF_FILE_CHECK(!required, path, where, ": no '", key, "' in the frame or at the top level");
      return fallback;
    };
    Camera c;
    // Sizes are whole positive pixel counts; checked before the cast (a huge double does not fit
    // an int).
    auto size = [&](const char* key) {
      const double v = get(key, 0, true);
      WSNERF_FILE_CHECK(v >= 1 && v <= (1 << 20) && v == std::floor(v), path, where, ": '", key,
                        "' must be a whole number of pixels in [1, 1048576], got ", v);
      return static_cast<int>(v);
    };
    c.width = size("w");
    c.height = size("h");
    double fl_x = get("fl_x", -1, false);
    if (fl_x < 0) {
      double angle = get("camera_angle_x", -1, false);
      WSNERF_FILE_CHECK(angle > 0, path, where, ": needs 'fl_x' or 'camera_angle_x'");
      fl_x = 0.5 * c.width / std::tan(0.5 * angle);
    }
    c.fx = fl_x;
    c.fy = get("fl_y", fl_x, false);
    c.cx = get("cx", 0.5 * c.width, false);
    c.cy = get("cy", 0.5 * c.height, false);
    c.distortion.k1 = get("k1", 0, false);
    c.distortion.k2 = get("k2", 0, false);
    c.distortion.p1 = get("p1", 0, false);
    c.distortion.p2 = get("p2", 0, false);
    c.distortion.k3 = get("k3", 0, false);
    WSNERF_FILE_CHECK(f.contains("transform_matrix") && f["transform_matrix"].is_array() &&
                          (f["transform_matrix"].size() == 4 || f["transform_matrix"].size() == 3),
                      path, where, ": 'transform_matrix' must be a 4x4 (or 3x4) array");
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    const Json& tm = f["transform_matrix"];
    for (size_t r = 0; r < tm.size(); ++r) {
      WSNERF_FILE_CHECK(tm[r].is_array() && tm[r].size() == 4, path, where,
                        ": transform_matrix row ", r, " must have 4 numbers");
      for (int k = 0; k < 4; ++k) {
        WSNERF_FILE_CHECK(tm[r][k].is_number() && std::isfinite(tm[r][k].get<double>()), path, where,
                          ": transform_matrix[", r, "][", k, "] is not a finite number");
        m(r, k) = tm[r][k].get<double>();
      }
    }
    WSNERF_FILE_CHECK(IsRotation(m.block<3, 3>(0, 0), 1e-4), path, where,
                      ": transform_matrix rotation is not orthonormal (scaled poses are not supported)");
    c.world_from_camera = OpenCvFromOpenGl(m);
    try {
      c.Check();
    } catch (const UserError& e) {
      throw FileError(path, where + ": " + e.what());
    }
    frame.camera = c;
    out.frames.push_back(frame);
  }
  return out;
}

void WriteTransformsJson(const std::string& path, const Scene& scene,
                         const std::vector<std::string>& file_paths) {
  WSNERF_USER_CHECK(!scene.views.empty(), "transforms writer: scene '", scene.name, "' has no views");
  WSNERF_USER_CHECK(file_paths.empty() || file_paths.size() == scene.views.size(),
                    "transforms writer: ", file_paths.size(), " file paths for ", scene.views.size(), " views");
  const std::string base = fs::path(path).parent_path().string();
  const Camera& c0 = scene.views.front().camera;
  bool shared = true;
  for (const View& v : scene.views) {
    const Camera& c = v.camera;
    shared &= c.fx == c0.fx && c.fy == c0.fy && c.cx == c0.cx && c.cy == c0.cy &&
              c.width == c0.width && c.height == c0.height && c.distortion.k1 == c0.distortion.k1 &&
              c.distortion.k2 == c0.distortion.k2 && c.distortion.p1 == c0.distortion.p1 &&
              c.distortion.p2 == c0.distortion.p2 && c.distortion.k3 == c0.distortion.k3;
  }
  auto intrinsics = [](Json* j, const Camera& c) {
    (*j)["fl_x"] = c.fx;
    (*j)["fl_y"] = c.fy;
    (*j)["cx"] = c.cx;
    (*j)["cy"] = c.cy;
    (*j)["w"] = c.width;
    (*j)["h"] = c.height;
    (*j)["k1"] = c.distortion.k1;
    (*j)["k2"] = c.distortion.k2;
    (*j)["p1"] = c.distortion.p1;
    (*j)["p2"] = c.distortion.p2;
    if (c.distortion.k3 != 0) (*j)["k3"] = c.distortion.k3;
  };
  Json j;
  j["camera_model"] = "OPENCV";
  if (shared) intrinsics(&j, c0);
  j["llffhold"] = scene.hold;
  j["wsnerf_near"] = scene.near;
  j["wsnerf_far"] = scene.far;
  bool test_gt = true;
  Json frames = Json::array();
  for (size_t i = 0; i < scene.views.size(); ++i) {
    const View& v = scene.views[i];
    Json f;
    std::string fp;
    if (!file_paths.empty()) {
      fp = file_paths[i];
    } else if (!v.image_path.empty()) {
      fp = RelativeTo(scene.ResolvePath(v.image_path), base);
    } else {
      fp = "nv/" + v.name + ".png";
    }
    if (v.image_path.empty()) test_gt = false;
    f["file_path"] = fp;
    f["transform_matrix"] = PoseJson(OpenGlFromOpenCv(v.camera.world_from_camera));
    if (!shared) intrinsics(&f, v.camera);
    frames.push_back(f);
  }
  j["wsnerf_test_gt"] = test_gt;
  j["frames"] = frames;
  WriteJsonFile(path, j);
}

void WriteHoldFile(const std::string& dir, int hold) {
  WSNERF_USER_CHECK(hold >= 0, "hold must be >= 0");
  CreateDirectories(dir);
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::string name = entry.path().filename().string();
    if (name.rfind("hold=", 0) == 0 && name != "hold=" + std::to_string(hold)) fs::remove(entry.path());
  }
  WriteFileAtomic((fs::path(dir) / ("hold=" + std::to_string(hold))).string(), "");
}

void WriteScenePoseFiles(const std::string& dir, const Scene& scene, const SceneWriteOptions& options) {
  options.Check();
  CreateDirectories(dir);
  if (options.poses_bounds) WritePosesBounds((fs::path(dir) / "poses_bounds.npy").string(), scene);
  if (options.transforms_json) WriteTransformsJson((fs::path(dir) / "transforms.json").string(), scene);
  if (options.hold_file) WriteHoldFile(dir, scene.hold);
  if (options.colmap) {
    ColmapModel model;
    std::map<std::string, uint32_t> camera_ids;
    uint32_t next_image = 1;
    for (const View& v : scene.views) {
      ColmapCamera cam = ColmapCameraFromCamera(v.camera, 0);
      std::string key = cam.model + std::to_string(cam.width) + "x" + std::to_string(cam.height);
      for (double p : cam.params) key += "," + std::to_string(p);
      auto it = camera_ids.find(key);
      if (it == camera_ids.end()) {
        uint32_t id = static_cast<uint32_t>(camera_ids.size() + 1);
        it = camera_ids.emplace(key, id).first;
        cam.camera_id = id;
        model.cameras[id] = cam;
      }
      ColmapImage im;
      im.image_id = next_image++;
      im.camera_id = it->second;
      std::string ext = v.image_path.empty() ? ".png" : fs::path(v.image_path).extension().string();
      im.name = v.name + ext;
      ColmapPoseFromCamera(v.camera, &im.camera_from_world_q, &im.camera_from_world_t);
      model.images[im.image_id] = im;
    }
    WriteColmapModel((fs::path(dir) / "sparse" / "0").string(), model, options.colmap_binary);
  }
}

}  // namespace wsnerf
