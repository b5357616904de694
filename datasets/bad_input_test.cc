// The bad-input matrix (issue 14, item 5): every input kind the harness reads x the faults a user
// meets (missing, empty, truncated, wrong type, wrong size, non-finite), each a test that checks
// the input is refused with a UserError (exit code 2) naming the file, and where it applies the
// field. BadInputMatrix.DocumentMatchesTheTests renders the messages into a Markdown table and
// compares it with docs/bad_input_matrix.md; regenerate that file with
//   WSNERF_UPDATE_BAD_INPUT_MATRIX=1 build/datasets/wsnerf_bad_input_test
//       --gtest_filter=BadInputMatrix.DocumentMatchesTheTests   (one command line)
// Temporary folders appear as DIR in the table.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json_config.h"
#include "core/mat_file.h"
#include "core/npy.h"
#include "core/safetensors.h"
#include "core/testing.h"
#include "datasets/colmap_model.h"
#include "datasets/scene_io.h"
#include "engine/trainer/train_options.h"
#include "networks/nafnet.h"
#include "reports/matrix.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

// One row: `make` writes the input under `dir` and returns the path handed to the reader;
// `read` reads it the way the harness does. `expect`: substrings of the message (besides the path).
// `accepted`: the generic reader accepts the input by design and its consumer checks it (the
// note says which row does).
struct Row {
  std::string kind, fault;
  std::function<std::string(const std::string& dir)> make;
  std::function<void(const std::string& path)> read;
  std::vector<std::string> expect;
  std::string note = "";
  bool accepted = false;
  bool names_path = true;  // false: a known gap, said in `note` (the table shows it)
};

std::string Write(const std::string& path, const std::string& bytes) {
  WriteFileAtomic(path, bytes);
  return path;
}
std::string Half(const std::string& bytes) { return bytes.substr(0, bytes.size() / 2); }

// --- valid inputs the rows break --------------------------------------------------------------
std::string PngBytes(const std::string& dir) {
  const std::string path = dir + "/valid.png";
  WriteImage(path, Image{at::rand({6, 8, 3}), ColorSpace::kSrgb});
  return ReadFileToString(path);
}
// A PFM (portable float map; OpenImageIO reads it as linear float): 2x2 RGB.
std::string Pfm(float first) {
  std::string out = "PF\n2 2\n-1.0\n";
  std::vector<float> v(12, 0.5f);
  v[0] = first;
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  return out;
}
std::string NpyBytes() { return SerializeNpy(at::arange(6, at::kDouble).view({2, 3})); }
std::string SafetensorsBytes() {
  return SerializeSafetensors({{"w", at::ones({2, 3})}, {"b", at::zeros({3})}});
}
// Minimal uncompressed MAT v5 with one real double matrix (class and data type selectable).
std::string MatBytes(const std::string& name, int rows, int cols, const std::vector<double>& values,
                     uint32_t class_type = 6, uint32_t data_type = 9, int declared_extra = 0) {
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  auto element = [&](uint32_t type, const std::string& payload, int extra = 0) {
    std::string e = u32(type) + u32(static_cast<uint32_t>(payload.size() + extra)) + payload;
    e.append((8 - payload.size() % 8) % 8, '\0');
    return e;
  };
  std::string header = "MATLAB 5.0 MAT-file, bad_input_test";
  header.resize(116, ' ');
  header += std::string(8, '\0');
  header += std::string("\x00\x01", 2) + "IM";
  std::string body = element(6, u32(class_type) + u32(0));
  body += element(5, u32(rows) + u32(cols));
  body += element(1, name);
  body += element(data_type, std::string(reinterpret_cast<const char*>(values.data()),
                                         values.size() * sizeof(double)));
  return header + u32(14) + u32(static_cast<uint32_t>(body.size() + declared_extra)) + body;
}
const std::vector<double> kMu = {1, 2, 3};

// COLMAP model of one PINHOLE camera and one image, binary or text, with one thing replaced.
struct ColmapEdit {
  std::string cameras, images;  // when non-empty, replace the file's content
  bool remove_images = false;
};
std::string ColmapModelDir(const std::string& dir, bool binary, const ColmapEdit& edit = {}) {
  ColmapModel model;
  ColmapCamera c;
  c.camera_id = 1;
  c.model = "PINHOLE";
  c.width = 8;
  c.height = 6;
  c.params = {5, 5, 4, 3};
  model.cameras[1] = c;
  ColmapImage im;
  im.image_id = 1;
  im.camera_id = 1;
  im.name = "a.png";
  model.images[1] = im;
  const std::string sparse = dir + "/sparse";
  WriteColmapModel(sparse, model, binary);
  const std::string ext = binary ? ".bin" : ".txt";
  if (!edit.cameras.empty()) Write(sparse + "/cameras" + ext, edit.cameras == "<empty>" ? "" : edit.cameras);
  if (!edit.images.empty()) Write(sparse + "/images" + ext, edit.images == "<empty>" ? "" : edit.images);
  if (edit.remove_images) fs::remove(sparse + "/images" + ext);
  return sparse;
}
std::string CamerasBin(int64_t count, int32_t model_id, double param0, bool cut = false) {
  std::string out;
  auto put = [&](const auto& v) { out.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  put(static_cast<uint64_t>(count));
  put(uint32_t{1});
  put(model_id);
  put(uint64_t{8});
  put(uint64_t{6});
  put(param0);
  for (double p : {5.0, 4.0, 3.0}) put(p);
  return cut ? out.substr(0, out.size() - 5) : out;
}

// poses_bounds.npy rows: [R | t | hwf] (3x5, LLFF [down, right, backwards] columns) + near, far.
at::Tensor PosesBoundsRows(int64_t rows, int64_t cols = 17) {
  at::Tensor t = at::zeros({rows, cols}, at::kDouble);
  for (int64_t i = 0; i < rows; ++i) {
    auto r = t[i];
    // down = -y... any rotation works; this one is the LLFF identity camera.
    const double m[15] = {0, 1, 0, 0, 6, 1, 0, 0, 0, 8, 0, 0, -1, 0, 5};
    for (int k = 0; k < std::min<int64_t>(15, cols); ++k) r[k] = m[k];
    if (cols >= 17) {
      r[15] = 1.0;
      r[16] = 10.0;
    }
  }
  return t;
}

Json TransformsJson() {
  Json frame = {{"file_path", "images/a.png"},
                {"transform_matrix", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}}};
  return Json{{"camera_model", "OPENCV"}, {"w", 8},  {"h", 6},  {"fl_x", 5},
              {"fl_y", 5},                {"cx", 4}, {"cy", 3}, {"frames", Json::array({frame})}};
}

std::string MatrixText() {
  return R"({"name": "m", "datasets": [{"name": "motion", "root": "d"}], "methods": ["nerf"],
             "seeds": [0]})";
}

// A run's config.json the way `wsnerf render` reads it (methods/run_method.cc: RenderRun, then
// OptionsFromConfig).
void ReadConfig(const std::string& path) {
  Json config = ReadJsonFile(path);
  WSNERF_FILE_CHECK(config.is_object() && config.contains("trainer"), path, "lacks trainer");
  ReadCheckedTrainerOptions(config.at("trainer"), path);
}

NafNetOptions SmallNafNet() {
  NafNetOptions o;
  o.width = 4;
  o.encoder_blocks = {1, 1};
  o.decoder_blocks = {1, 1};
  return o;
}
void LoadNafNet(const std::string& path) {
  NafNet net(SmallNafNet());
  LoadNafNetWeights(*net, path);
}
std::map<std::string, at::Tensor> NafNetTensors() {
  NafNet net(SmallNafNet());
  return NafNetStateDict(*net);
}
const char* kNafKey = "intro.weight";

std::vector<Row> Rows() {
  std::vector<Row> rows;
  auto add = [&](Row r) { rows.push_back(std::move(r)); };
  auto read_image = [](const std::string& p) { (void)ReadImage(p); };
  auto read_npy = [](const std::string& p) { (void)ReadNpy(p); };
  auto read_st = [](const std::string& p) { (void)ReadSafetensors(p).Get("w", {2, 3}); };
  auto read_mat = [](const std::string& p) { (void)ReadMatMatrix(p, "mu_prisparam"); };
  auto read_colmap = [](const std::string& p) { (void)ReadColmapModel(p); };
  auto read_pb = [](const std::string& p) { (void)ReadPosesBounds(p); };
  auto read_tj = [](const std::string& p) { (void)ReadTransformsJson(p); };
  auto read_matrix = [](const std::string& p) { (void)ReadMatrixFile(p); };

  // image (ReadImage: PNG, JPEG, BMP, TIFF, EXR, PFM through OpenImageIO)
  add({"image", "missing", [](auto d) { return d + "/none.png"; }, read_image, {"does not exist"}});
  add({"image", "empty", [](auto d) { return Write(d + "/e.png", ""); }, read_image, {"empty"}});
  add({"image", "truncated", [](auto d) { return Write(d + "/t.png", Half(PngBytes(d))); }, read_image,
       {"corrupt or truncated"}});
  add({"image", "wrong type", [](auto d) { return Write(d + "/text.png", "this is not an image\n"); },
       read_image, {"cannot read image"}});
  add({"image", "wrong size", [](auto d) { return Write(d + "/big.pfm", "PF\n100000 1\n-1.0\n" + std::string(12, '\0')); },
       read_image, {}});
  add({"image", "non-finite", [](auto d) { return Write(d + "/nan.pfm", Pfm(std::numeric_limits<float>::quiet_NaN())); },
       read_image, {"NaN or infinite"}});

  // npy (ReadNpy)
  add({"npy", "missing", [](auto d) { return d + "/none.npy"; }, read_npy, {"does not exist"}});
  add({"npy", "empty", [](auto d) { return Write(d + "/e.npy", ""); }, read_npy, {"too short"}});
  add({"npy", "truncated", [](auto d) { return Write(d + "/t.npy", NpyBytes().substr(0, NpyBytes().size() - 4)); },
       read_npy, {"npy data has", "need 48"}});
  add({"npy", "wrong type", [](auto d) {
         std::string b = NpyBytes();
         b.replace(b.find("<f8"), 3, "<c8");
         return Write(d + "/c.npy", b); },
       read_npy, {"unsupported .npy dtype '<c8'"}});
  add({"npy", "wrong size", [](auto d) {
         std::string b = NpyBytes();
         b.replace(b.find("(2, 3)"), 6, "(2, 4)");
         return Write(d + "/s.npy", b); },
       read_npy, {"shape and dtype need 64"}});
  add({"npy", "non-finite", [](auto d) {
         return Write(d + "/nan.npy", SerializeNpy(at::full({2}, std::numeric_limits<double>::quiet_NaN(), at::kDouble))); },
       read_npy, {}, "read as stored: the consumer checks (see poses_bounds.npy, weights)", true});

  // safetensors (ReadSafetensors + Get with the expected shape)
  add({"safetensors", "missing", [](auto d) { return d + "/none.safetensors"; }, read_st, {"does not exist"}});
  add({"safetensors", "empty", [](auto d) { return Write(d + "/e.safetensors", ""); }, read_st, {"too short"}});
  add({"safetensors", "truncated", [](auto d) { return Write(d + "/t.safetensors", Half(SafetensorsBytes())); },
       read_st, {}});
  add({"safetensors", "wrong type", [](auto d) {
         std::string b = SafetensorsBytes();
         b.replace(b.find("\"F32\""), 5, "\"C64\"");
         return Write(d + "/c.safetensors", b); },
       read_st, {"unsupported dtype \"C64\""}});
  add({"safetensors", "wrong size", [](auto d) {
         return Write(d + "/s.safetensors", SerializeSafetensors({{"w", at::ones({3, 2})}})); },
       read_st, {"tensor 'w' has shape [3, 2], expected [2, 3]"}});
  add({"safetensors", "non-finite", [](auto d) {
         return Write(d + "/nan.safetensors", SerializeSafetensors({{"w", at::full({2, 3}, NAN)}})); },
       read_st, {}, "read as stored: the loaders check (see weights)", true});

  // MAT v5 (ReadMatMatrix through libmatio; the NIQE model file)
  add({"MAT", "missing", [](auto d) { return d + "/none.mat"; }, read_mat, {"does not exist"}});
  add({"MAT", "empty", [](auto d) { return Write(d + "/e.mat", ""); }, read_mat, {"too small"}});
  add({"MAT", "truncated", [](auto d) {
         const std::string b = MatBytes("mu_prisparam", 1, 3, kMu);
         return Write(d + "/t.mat", b.substr(0, b.size() - 12)); },
       read_mat, {"truncated MAT file"}});
  add({"MAT", "wrong type", [](auto d) {
         return Write(d + "/single.mat", MatBytes("mu_prisparam", 1, 3, kMu, /*mxSINGLE*/ 7, 9)); },
       read_mat, {"'mu_prisparam'"}});
  add({"MAT", "wrong size", [](auto d) {
         return Write(d + "/s.mat", MatBytes("mu_prisparam", 1, 3, kMu, 6, 9, /*declared_extra=*/64)); },
       read_mat, {"declares"}});
  add({"MAT", "non-finite", [](auto d) {
         return Write(d + "/nan.mat", MatBytes("mu_prisparam", 1, 3, {1, NAN, 3})); },
       read_mat, {}, "read as stored: the NIQE model loader checks its values", true});

  // COLMAP binary model (ReadColmapModel on sparse/0 with .bin files)
  add({"COLMAP bin", "missing", [](auto d) { return ColmapModelDir(d, true, {"", "", true}); }, read_colmap,
       {"images.bin", "missing"}});
  add({"COLMAP bin", "empty", [](auto d) { return ColmapModelDir(d, true, {"<empty>", ""}); }, read_colmap,
       {"cameras.bin", "truncated while reading number of cameras"}});
  add({"COLMAP bin", "truncated", [](auto d) { return ColmapModelDir(d, true, {CamerasBin(1, 1, 5, true), ""}); },
       read_colmap, {"cameras.bin", "truncated while reading params"}});
  add({"COLMAP bin", "wrong type", [](auto d) { return ColmapModelDir(d, true, {CamerasBin(1, 99, 5), ""}); },
       read_colmap, {"cameras.bin", "unsupported model id 99"}});
  add({"COLMAP bin", "wrong size", [](auto d) { return ColmapModelDir(d, true, {CamerasBin(1000, 1, 5), ""}); },
       read_colmap, {"cameras.bin", "camera count 1000 exceeds the file size"}});
  add({"COLMAP bin", "non-finite", [](auto d) { return ColmapModelDir(d, true, {CamerasBin(1, 1, NAN), ""}); },
       read_colmap, {"cameras.bin", "non-finite camera parameter"}});

  // COLMAP text model
  add({"COLMAP txt", "missing", [](auto d) { return ColmapModelDir(d, false, {"", "", true}); }, read_colmap,
       {"images.txt", "missing"}});
  add({"COLMAP txt", "empty", [](auto d) { return ColmapModelDir(d, false, {"<empty>", ""}); }, read_colmap,
       {"images.txt", "refers to missing camera 1"}});
  add({"COLMAP txt", "truncated", [](auto d) { return ColmapModelDir(d, false, {"1 PINHOLE 8 6 5 5\n", ""}); },
       read_colmap, {"cameras.txt", "line 1", "PARAMS"}});
  add({"COLMAP txt", "wrong type", [](auto d) { return ColmapModelDir(d, false, {"1 PINHOLE eight 6 5 5 4 3\n", ""}); },
       read_colmap, {"cameras.txt", "line 1", "WIDTH"}});
  add({"COLMAP txt", "wrong size", [](auto d) { return ColmapModelDir(d, false, {"1 PINHOLE 0 6 5 5 4 3\n", ""}); },
       read_colmap, {"cameras.txt", "bad size"}});
  add({"COLMAP txt", "non-finite", [](auto d) { return ColmapModelDir(d, false, {"1 PINHOLE 8 6 inf 5 4 3\n", ""}); },
       read_colmap, {"cameras.txt"}});

  // poses_bounds.npy (ReadPosesBounds)
  add({"poses_bounds.npy", "missing", [](auto d) { return d + "/poses_bounds.npy"; }, read_pb, {"does not exist"}});
  add({"poses_bounds.npy", "empty", [](auto d) { return Write(d + "/poses_bounds.npy", ""); }, read_pb, {"too short"}});
  add({"poses_bounds.npy", "truncated", [](auto d) {
         return Write(d + "/poses_bounds.npy", Half(SerializeNpy(PosesBoundsRows(3)))); }, read_pb, {}});
  add({"poses_bounds.npy", "wrong type", [](auto d) {
         return Write(d + "/poses_bounds.npy", "{\"poses\": []}\n"); }, read_pb, {"not a .npy file"}});
  add({"poses_bounds.npy", "wrong size", [](auto d) {
         return Write(d + "/poses_bounds.npy", SerializeNpy(PosesBoundsRows(3, 15))); },
       read_pb, {"expected shape (N, 17), got [3, 15]"}});
  add({"poses_bounds.npy", "non-finite", [](auto d) {
         at::Tensor t = PosesBoundsRows(3);
         t[1][9] = std::numeric_limits<double>::infinity();
         return Write(d + "/poses_bounds.npy", SerializeNpy(t)); },
       read_pb, {"row 1 column 9 is not finite"}});

  // transforms.json (ReadTransformsJson)
  add({"transforms.json", "missing", [](auto d) { return d + "/transforms.json"; }, read_tj, {"does not exist"}});
  add({"transforms.json", "empty", [](auto d) { return Write(d + "/transforms.json", ""); }, read_tj, {"invalid JSON"}});
  add({"transforms.json", "truncated", [](auto d) {
         return Write(d + "/transforms.json", Half(TransformsJson().dump())); }, read_tj, {"invalid JSON"}});
  add({"transforms.json", "wrong type", [](auto d) {
         Json j = TransformsJson();
         j["frames"][0]["transform_matrix"][1][2] = "one";
         return Write(d + "/transforms.json", j.dump()); },
       read_tj, {"frames[0]", "transform_matrix[1][2]"}});
  add({"transforms.json", "wrong size", [](auto d) {
         Json j = TransformsJson();
         j["frames"][0]["transform_matrix"].erase(1);
         j["frames"][0]["transform_matrix"].erase(1);
         return Write(d + "/transforms.json", j.dump()); },
       read_tj, {"frames[0]", "'transform_matrix' must be a 4x4"}});
  add({"transforms.json", "non-finite", [](auto d) {
         std::string text = TransformsJson().dump();
         text.replace(text.find("\"fl_x\":5"), 8, "\"fl_x\":1e999");
         return Write(d + "/transforms.json", text); },
       read_tj, {"number is out of range"}, "JSON has no NaN/Inf literals: 1e999 is the nearest"});

  // matrix JSON (ReadMatrixFile)
  add({"matrix JSON", "missing", [](auto d) { return d + "/none.json"; }, read_matrix, {"does not exist"}});
  add({"matrix JSON", "empty", [](auto d) { return Write(d + "/e.json", ""); }, read_matrix, {"invalid JSON"}});
  add({"matrix JSON", "truncated", [](auto d) { return Write(d + "/t.json", Half(MatrixText())); }, read_matrix,
       {"invalid JSON"}});
  add({"matrix JSON", "wrong type", [](auto d) {
         Json j = Json::parse(MatrixText());
         j["seeds"] = "0";
         return Write(d + "/w.json", j.dump()); },
       read_matrix, {"seeds"}});
  add({"matrix JSON", "wrong size", [](auto d) {
         Json j = Json::parse(MatrixText());
         j["methods"] = Json::array();
         return Write(d + "/s.json", j.dump()); },
       read_matrix, {"no methods"}});
  add({"matrix JSON", "non-finite", [](auto d) {
         std::string text = MatrixText();
         text.replace(text.find("[0]"), 3, "[1e999]");
         return Write(d + "/n.json", text); },
       read_matrix, {"number is out of range"}});

  // config JSON (a run's config.json: the trainer block through ReadTrainerOptions)
  add({"config JSON", "missing", [](auto d) { return d + "/config.json"; }, ReadConfig, {"does not exist"}});
  add({"config JSON", "empty", [](auto d) { return Write(d + "/config.json", ""); }, ReadConfig, {"invalid JSON"}});
  add({"config JSON", "truncated", [](auto d) {
         return Write(d + "/config.json", "{\"trainer\": {\"iterations\": 10, "); }, ReadConfig, {"invalid JSON"}});
  add({"config JSON", "wrong type", [](auto d) {
         return Write(d + "/config.json", R"({"trainer": {"iterations": "many"}})"); }, ReadConfig,
       {"trainer.iterations"}});
  add({"config JSON", "wrong size", [](auto d) {
         return Write(d + "/config.json", R"({"trainer": {"iterations": -5}})"); }, ReadConfig, {"iterations"}});
  add({"config JSON", "non-finite", [](auto d) {
         return Write(d + "/config.json", R"({"trainer": {"lr_mlp_init": 1e999}})"); }, ReadConfig,
       {"number is out of range"}});

  // weights (a NAFNet safetensors file through LoadNafNetWeights; DINOv2 and LPIPS loaders
  // refuse the same faults: engine/trainer/trainer_faults_test.cc, WeightFaults.*)
  add({"weights", "missing", [](auto d) { return d + "/nafnet.safetensors"; }, LoadNafNet, {"does not exist"}});
  add({"weights", "empty", [](auto d) { return Write(d + "/nafnet.safetensors", ""); }, LoadNafNet, {"too short"}});
  add({"weights", "truncated", [](auto d) {
         return Write(d + "/nafnet.safetensors", Half(SerializeSafetensors(NafNetTensors()))); }, LoadNafNet, {}});
  add({"weights", "wrong type", [](auto d) {
         auto t = NafNetTensors();
         t[kNafKey] = at::zeros(t[kNafKey].sizes(), at::kInt);
         return Write(d + "/nafnet.safetensors", SerializeSafetensors(t)); },
       LoadNafNet, {"'intro.weight'", "not floating point"}});
  add({"weights", "wrong size", [](auto d) {
         auto t = NafNetTensors();
         t[kNafKey] = at::zeros({1, 2, 3});
         return Write(d + "/nafnet.safetensors", SerializeSafetensors(t)); },
       LoadNafNet, {"'intro.weight' has shape [1, 2, 3]"}});
  add({"weights", "non-finite", [](auto d) {
         auto t = NafNetTensors();
         t[kNafKey].view(-1)[0] = NAN;
         return Write(d + "/nafnet.safetensors", SerializeSafetensors(t)); },
       LoadNafNet, {"'intro.weight' holds NaN or Inf"}});
  return rows;
}

struct Outcome {
  bool threw_user_error = false;
  std::string message;  // with the temp folder replaced by DIR
  std::string path;
  std::string raw_message;
};

Outcome RunRow(const Row& row, const std::string& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  Outcome out;
  out.path = row.make(dir);
  try {
    row.read(out.path);
  } catch (const UserError& e) {
    out.threw_user_error = true;
    out.raw_message = e.what();
  } catch (const std::exception& e) {
    out.raw_message = std::string("NOT A UserError: ") + e.what();
  }
  std::string m = out.raw_message;
  for (size_t pos; (pos = m.find(dir)) != std::string::npos;) m.replace(pos, dir.size(), "DIR");
  out.message = m;
  return out;
}

std::string TestName(const Row& row) {
  std::string name = row.kind + "_" + row.fault;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

class BadInput : public ::testing::TestWithParam<Row> {};

TEST_P(BadInput, IsRefusedWithThePathAndTheReason) {
  const Row& row = GetParam();
  const std::string dir = testing::MakeTempDir("bad_input_" + TestName(row));
  const Outcome out = RunRow(row, dir);
  if (row.accepted) {
    EXPECT_TRUE(out.raw_message.empty()) << "documented as accepted, got: " << out.raw_message;
  } else {
    ASSERT_TRUE(out.threw_user_error) << (out.raw_message.empty() ? "accepted" : out.raw_message);
    if (row.names_path) {
      EXPECT_NE(out.raw_message.find(out.path), std::string::npos)
          << "the message does not name " << out.path << ": " << out.raw_message;
    } else {
      // A known gap (row.note): when it is fixed, set names_path back to true.
      EXPECT_EQ(out.raw_message.find(out.path), std::string::npos) << row.note;
    }
    for (const std::string& e : row.expect) {
      EXPECT_NE(out.raw_message.find(e), std::string::npos) << "'" << e << "' not in: " << out.raw_message;
    }
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Matrix, BadInput, ::testing::ValuesIn(Rows()),
                         [](const ::testing::TestParamInfo<Row>& info) { return TestName(info.param); });

std::string Markdown() {
  std::ostringstream md;
  md << "# Bad-input matrix\n\n"
     << "What a user gets for each input kind the harness reads and each fault. Every row is a test\n"
     << "(`datasets/bad_input_test.cc`, `BadInput.IsRefusedWithThePathAndTheReason/<Kind>_<fault>`);\n"
     << "this file is generated from those tests and checked against them\n"
     << "(`BadInputMatrix.DocumentMatchesTheTests`). Every refusal is a `UserError` (the `wsnerf` exit\n"
     << "code 2) whose message starts with the file's path; DIR stands for the folder of the input.\n"
     << "Weight files with right names but wrong shapes or non-finite values are also tested for the\n"
     << "DINOv2 and LPIPS loaders (`engine/trainer/trainer_faults_test.cc`, `WeightFaults.*`).\n\n"
     << "| Input | Fault | Message |\n|---|---|---|\n";
  const std::string dir = testing::MakeTempDir("bad_input_doc");
  for (const Row& row : Rows()) {
    const Outcome out = RunRow(row, dir);
    std::string m = row.accepted ? "accepted: " + row.note : out.message;
    if (!row.accepted && !row.names_path) m += " (gap: " + row.note + ")";
    for (size_t pos = 0; (pos = m.find('|', pos)) != std::string::npos; pos += 2) m.replace(pos, 1, "\\|");
    for (char& c : m)
      if (c == '\n') c = ' ';
    if (m.size() > 300) m = m.substr(0, 297) + "...";
    md << "| " << row.kind << " | " << row.fault << " | " << m << " |\n";
  }
  fs::remove_all(dir);
  return md.str();
}

TEST(BadInputMatrix, DocumentMatchesTheTests) {
  const std::string path = std::string(WSNERF_SOURCE_DIR) + "/docs/bad_input_matrix.md";
  const std::string md = Markdown();
  if (const char* update = std::getenv("WSNERF_UPDATE_BAD_INPUT_MATRIX"); update && *update == '1') {
    WriteFileAtomic(path, md);
  }
  ASSERT_TRUE(fs::exists(path)) << path << " is missing: run with WSNERF_UPDATE_BAD_INPUT_MATRIX=1";
  EXPECT_EQ(ReadFileToString(path), md)
      << path << " is stale: run this test with WSNERF_UPDATE_BAD_INPUT_MATRIX=1 and commit the file";
}

}  // namespace
}  // namespace wsnerf
