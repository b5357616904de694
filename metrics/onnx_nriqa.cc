#include "metrics/onnx_nriqa.h"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <mutex>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/weights.h"

namespace wsnerf {

namespace {

constexpr char kFormat[] = "wsnerf-onnx-nriqa";
constexpr char kPrefix[] = "onnx:";

// Rethrows a JsonObjectReader message ("<path>.<field>: ..." or "<path>: ...") as a FileError
// whose reason starts with the field.
[[noreturn]] void RethrowAsFileError(const std::string& path, const UserError& e) {
  std::string reason = e.what();
  if (reason.rfind(path, 0) == 0) {
    reason = reason.substr(path.size());
    if (!reason.empty() && (reason[0] == '.' || reason[0] == ':')) reason = reason.substr(1);
    if (!reason.empty() && reason[0] == ' ') reason = reason.substr(1);
  }
  throw FileError(path, reason);
}

OnnxResize ParseResize(const std::string& path, const std::string& s) {
  if (std::optional<OnnxResize> r = FindEnum<OnnxResize>(s)) return *r;
  throw FileError(path, "resize: unknown mode '" + s + "' (known: " + EnumNameList<OnnxResize>() + ")");
}

OnnxReduction ParseReduction(const std::string& path, const std::string& s) {
  if (std::optional<OnnxReduction> r = FindEnum<OnnxReduction>(s)) return *r;
  throw FileError(path, "reduction: unknown reduction '" + s + "' (known: " + EnumNameList<OnnxReduction>() + ")");
}

// Minimal protobuf walking (wire format) over a bounded byte range; every length is checked
// against what is left, so truncated or hostile files end in a FileError.
class ProtoReader {
 public:
  ProtoReader(const char* begin, const char* end, const std::string& name)
      : p_(begin), end_(end), name_(name) {}
  bool Done() const { return p_ >= end_; }
  uint64_t Varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      WSNERF_FILE_CHECK(p_ < end_, name_, "truncated ONNX protobuf (varint)");
      const uint8_t b = static_cast<uint8_t>(*p_++);
      v |= static_cast<uint64_t>(b & 0x7F) << shift;
      if ((b & 0x80) == 0) return v;
    }
    throw FileError(name_, "malformed ONNX protobuf (varint longer than 10 bytes)");
  }
  // Next field: number and wire type.
  void Key(uint32_t* field, uint32_t* wire) {
    const uint64_t k = Varint();
    *field = static_cast<uint32_t>(k >> 3);
    *wire = static_cast<uint32_t>(k & 7);
    WSNERF_FILE_CHECK(*field != 0, name_, "malformed ONNX protobuf (field number 0)");
  }
  // A length-delimited payload [begin, end).
  std::pair<const char*, const char*> Bytes() {
    const uint64_t n = Varint();
    WSNERF_FILE_CHECK(n <= static_cast<uint64_t>(end_ - p_), name_,
                      "truncated ONNX protobuf (a field of ", n, " bytes runs past the end)");
    const char* b = p_;
    p_ += n;
    return {b, p_};
  }
  void Skip(uint32_t wire) {
    switch (wire) {
      case 0: Varint(); return;
      case 1: Advance(8); return;
      case 2: Bytes(); return;
      case 5: Advance(4); return;
      default:
        throw FileError(name_, "malformed ONNX protobuf (wire type " + std::to_string(wire) + ")");
    }
  }

 private:
  void Advance(int64_t n) {
    WSNERF_FILE_CHECK(end_ - p_ >= n, name_, "truncated ONNX protobuf");
    p_ += n;
  }
  const char* p_;
  const char* end_;
  const std::string& name_;
};

// ValueInfoProto.name (field 1) or TensorProto.name (field 8).
std::string NameField(std::pair<const char*, const char*> range, uint32_t name_field,
                      const std::string& name) {
  ProtoReader r(range.first, range.second, name);
  std::string out;
  while (!r.Done()) {
    uint32_t field, wire;
    r.Key(&field, &wire);
    if (field == name_field && wire == 2) {
      const auto b = r.Bytes();
      out.assign(b.first, b.second);
    } else {
      r.Skip(wire);
    }
  }
  return out;
}

// OpenCV 4.6 exposes no accessor for the input blob shape before a forward pass; each mode is a
// plain cv::resize or a crop of the float image.
cv::Mat ToInputSize(const cv::Mat& image, const OnnxNriqaConfig& c) {
  if (c.AnySize() || (image.rows == c.input_height && image.cols == c.input_width)) return image;
  const cv::Size size(c.input_width, c.input_height);
  cv::Mat out;
  switch (c.resize) {
    case OnnxResize::kNone:
      throw UserError("onnx metric '" + c.name + "': image is " + std::to_string(image.cols) +
                      "x" + std::to_string(image.rows) + " (WxH) but the model takes " +
                      std::to_string(c.input_width) + "x" + std::to_string(c.input_height) +
                      " and its resize mode is 'none' (" + c.path + ")");
    case OnnxResize::kBilinear: cv::resize(image, out, size, 0, 0, cv::INTER_LINEAR); return out;
    case OnnxResize::kBicubic: cv::resize(image, out, size, 0, 0, cv::INTER_CUBIC); return out;
    case OnnxResize::kArea: cv::resize(image, out, size, 0, 0, cv::INTER_AREA); return out;
    case OnnxResize::kCenterCrop: {
      WSNERF_USER_CHECK(image.rows >= c.input_height && image.cols >= c.input_width,
                        "onnx metric '", c.name, "': image ", image.cols, "x", image.rows,
                        " (WxH) is smaller than the centre crop ", c.input_width, "x",
                        c.input_height, " (", c.path, ")");
      const int y0 = (image.rows - c.input_height) / 2, x0 = (image.cols - c.input_width) / 2;
      return image(cv::Rect(x0, y0, c.input_width, c.input_height)).clone();
    }
  }
  WSNERF_CHECK(false, "unhandled resize mode");
  return out;
}

}  // namespace

std::string OnnxResizeName(OnnxResize resize) {
  return EnumName(resize);
}

std::string OnnxReductionName(OnnxReduction reduction) {
  return EnumName(reduction);
}

void OnnxNriqaConfig::Check() const {
  WSNERF_FILE_CHECK(!name.empty(), path, "name: must be a non-empty string");
  for (char ch : name) {
    WSNERF_FILE_CHECK(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' ||
                          ch == '.',
                      path, "name: '", name, "' may hold only letters, digits, '_', '-', '.'");
  }
  WSNERF_FILE_CHECK(AnySize() || (input_height > 0 && input_width > 0), path,
                    "input_size: must be [H, W] with H, W >= 1, or \"any\"");
  WSNERF_FILE_CHECK(!AnySize() || resize == OnnxResize::kNone, path, "resize: '",
                    OnnxResizeName(resize), "' needs a fixed input_size (input_size is \"any\")");
  WSNERF_FILE_CHECK(std::isfinite(scale) && scale > 0.0, path, "scale: must be a positive number");
  for (int c = 0; c < 3; ++c) {
    WSNERF_FILE_CHECK(std::isfinite(mean[c]), path, "mean[", c, "]: must be finite");
    WSNERF_FILE_CHECK(std::isfinite(std_dev[c]) && std_dev[c] > 0.0, path, "std[", c,
                      "]: must be a positive number");
  }
  WSNERF_FILE_CHECK(output_index >= 0, path, "output_index: must be >= 0");
}

OnnxNriqaConfig ReadOnnxNriqaConfig(const std::string& path) {
  const Json json = ReadJsonFile(path);
  WSNERF_FILE_CHECK(json.is_object(), path, "not a JSON object");
  OnnxNriqaConfig c;
  c.path = path;
  try {
    JsonObjectReader r(json, path);
    std::string format;
    r.Require("format", &format);
    WSNERF_FILE_CHECK(format == kFormat, path, "format: expected \"", kFormat, "\", got \"", format,
                      "\"");
    r.Require("name", &c.name);
    r.Skip("input_size");
    if (json.contains("input_size")) {
      const Json& s = json["input_size"];
      if (s.is_string()) {
        WSNERF_FILE_CHECK(s.get<std::string>() == "any", path,
                          "input_size: expected [H, W] or \"any\", got ", s.dump());
      } else {
        WSNERF_FILE_CHECK(s.is_array() && s.size() == 2 && s[0].is_number_integer() &&
                              s[1].is_number_integer(),
                          path, "input_size: expected [H, W] or \"any\", got ", s.dump());
        c.input_height = s[0].get<int>();
        c.input_width = s[1].get<int>();
        WSNERF_FILE_CHECK(c.input_height > 0 && c.input_width > 0, path,
                          "input_size: H and W must be >= 1, got ", s.dump());
      }
    }
    std::string resize = "none", order = "RGB", reduction = "single";
    r.Read("resize", &resize);
    c.resize = ParseResize(path, resize);
    r.Read("color_order", &order);
    WSNERF_FILE_CHECK(order == "RGB" || order == "BGR", path,
                      "color_order: expected \"RGB\" or \"BGR\", got \"", order, "\"");
    c.bgr = order == "BGR";
    r.Read("scale", &c.scale);
    for (const char* key : {"mean", "std"}) {
      if (!json.contains(key)) {
        r.Skip(key);
        continue;
      }
      std::vector<double> v;
      r.Read(key, &v);
      WSNERF_FILE_CHECK(v.size() == 3, path, key,
                        ": expected 3 numbers (one per input channel), got ", v.size());
      std::copy(v.begin(), v.end(), (std::string(key) == "mean" ? c.mean : c.std_dev).begin());
    }
    r.Read("output_index", &c.output_index);
    r.Read("output_name", &c.output_name);
    WSNERF_FILE_CHECK(!(json.contains("output_index") && json.contains("output_name")), path,
                      "output_index and output_name: give one of them, not both");
    r.Read("reduction", &reduction);
    c.reduction = ParseReduction(path, reduction);
    r.Require("higher_is_better", &c.higher_is_better);
    r.Read("description", &c.description);
    r.Finish();
  } catch (const FileError&) {
    throw;
  } catch (const UserError& e) {
    RethrowAsFileError(path, e);
  }
  c.Check();
  return c;
}

std::string OnnxNriqaConfigPathFor(const std::string& onnx_path) {
  namespace fs = std::filesystem;
  const std::string beside = onnx_path + ".json";
  if (fs::is_regular_file(beside)) return beside;
  fs::path stem(onnx_path);
  stem.replace_extension(".json");
  if (fs::is_regular_file(stem)) return stem.string();
  throw FileError(onnx_path, "no ONNX metric config beside it: expected " + beside + " or " +
                                 stem.string() + " (see metrics/onnx_nriqa.h for the fields)");
}

OnnxGraphInfo ParseOnnxGraphInfo(const std::string& bytes, const std::string& name) {
  const char* begin = bytes.data();
  const char* end = begin + bytes.size();
  // ModelProto.graph = 7.
  std::pair<const char*, const char*> graph{nullptr, nullptr};
  ProtoReader model(begin, end, name);
  while (!model.Done()) {
    uint32_t field, wire;
    model.Key(&field, &wire);
    if (field == 7 && wire == 2) {
      graph = model.Bytes();
    } else {
      model.Skip(wire);
    }
  }
  WSNERF_FILE_CHECK(graph.first != nullptr, name, "not an ONNX model (no graph)");
  // GraphProto: initializer = 5 (TensorProto, name = 8), input = 11, output = 12 (ValueInfoProto,
  // name = 1).
  std::vector<std::string> inputs, initializers;
  OnnxGraphInfo info;
  ProtoReader g(graph.first, graph.second, name);
  while (!g.Done()) {
    uint32_t field, wire;
    g.Key(&field, &wire);
    if (wire == 2 && (field == 5 || field == 11 || field == 12)) {
      const auto b = g.Bytes();
      if (field == 5) initializers.push_back(NameField(b, 8, name));
      if (field == 11) inputs.push_back(NameField(b, 1, name));
      if (field == 12) info.outputs.push_back(NameField(b, 1, name));
    } else {
      g.Skip(wire);
    }
  }
  // IR < 4 lists initializers among the inputs too.
  for (const std::string& in : inputs) {
    if (std::find(initializers.begin(), initializers.end(), in) == initializers.end()) {
      info.inputs.push_back(in);
    }
  }
  WSNERF_FILE_CHECK(!info.outputs.empty(), name, "ONNX graph has no outputs");
  return info;
}

OnnxGraphInfo ReadOnnxGraphInfo(const std::string& onnx_path) {
  return ParseOnnxGraphInfo(ReadFileToString(onnx_path), onnx_path);
}

bool IsOnnxMetricName(const std::string& metric) { return metric.rfind(kPrefix, 0) == 0; }

std::string OnnxMetricPath(const std::string& metric) {
  WSNERF_USER_CHECK(IsOnnxMetricName(metric) && metric.size() > sizeof(kPrefix) - 1,
                    "'", metric, "' is not an ONNX metric (expected onnx:FILE)");
  return metric.substr(sizeof(kPrefix) - 1);
}

struct OnnxNriqa::Net {
  cv::dnn::Net net;
  std::mutex mutex;  // cv::dnn::Net::forward is not re-entrant
};

OnnxNriqa OnnxNriqa::FromFile(const std::string& onnx_path) {
  WSNERF_FILE_CHECK(std::filesystem::is_regular_file(onnx_path), onnx_path,
                    "ONNX metric model not found");
  return FromFiles(onnx_path, OnnxNriqaConfigPathFor(onnx_path));
}

OnnxNriqa OnnxNriqa::FromFiles(const std::string& onnx_path, const std::string& config_path) {
  WSNERF_FILE_CHECK(std::filesystem::is_regular_file(onnx_path), onnx_path,
                    "ONNX metric model not found");
  OnnxNriqa m;
  m.config_ = ReadOnnxNriqaConfig(config_path);
  m.onnx_path_ = onnx_path;
  const OnnxGraphInfo info = ReadOnnxGraphInfo(onnx_path);
  WSNERF_FILE_CHECK(info.inputs.size() == 1, onnx_path, "the model must have exactly one input, ",
                    "it has ", info.inputs.size());
  if (!m.config_.output_name.empty()) {
    WSNERF_FILE_CHECK(std::find(info.outputs.begin(), info.outputs.end(), m.config_.output_name) !=
                          info.outputs.end(),
                      config_path, "output_name: '", m.config_.output_name,
                      "' is not an output of ", onnx_path);
    m.output_name_ = m.config_.output_name;
  } else {
    WSNERF_FILE_CHECK(m.config_.output_index < static_cast<int>(info.outputs.size()), config_path,
                      "output_index: ", m.config_.output_index, " but ", onnx_path, " has ",
                      info.outputs.size(), " output(s)");
    m.output_name_ = info.outputs[m.config_.output_index];
  }
  m.net_ = std::make_shared<Net>();
  try {
    m.net_->net = cv::dnn::readNetFromONNX(onnx_path);
  } catch (const cv::Exception& e) {
    std::string reason = std::string("OpenCV dnn cannot import this ONNX file: ") + e.what();
    if (reason.find("Identity") != std::string::npos) {
      reason += " (OpenCV 4.6 fails on Identity nodes that alias initializers; strip them, e.g. "
                "with tools/export_weights.py --strip-identity)";
    }
    throw FileError(onnx_path, reason);
  }
  WSNERF_FILE_CHECK(!m.net_->net.empty(), onnx_path, "empty network");
  m.net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  m.net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return m;
}

at::Tensor OnnxNriqa::Preprocess(const at::Tensor& hwc) const {
  WSNERF_USER_CHECK(hwc.defined() && hwc.dim() == 3 && hwc.size(2) == 3,
                    "onnx metric '", config_.name, "': image must be HxWx3, got ", hwc.sizes());
  at::Tensor t = hwc.to(at::kCPU, at::kFloat).contiguous();
  WSNERF_USER_CHECK(at::isfinite(t).all().item<bool>(), "onnx metric '", config_.name,
                    "': non-finite pixel values");
  const cv::Mat image(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_32FC3,
                      t.data_ptr<float>());
  const cv::Mat sized = ToInputSize(image, config_);
  const int h = sized.rows, w = sized.cols;
  at::Tensor out = at::empty({1, 3, h, w}, at::kFloat);
  float* dst = out.data_ptr<float>();
  for (int c = 0; c < 3; ++c) {
    const int src_channel = config_.bgr ? 2 - c : c;
    const float scale = static_cast<float>(config_.scale);
    const float mean = static_cast<float>(config_.mean[c]);
    const float inv_std = static_cast<float>(1.0 / config_.std_dev[c]);
    for (int y = 0; y < h; ++y) {
      const float* row = sized.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        dst[(static_cast<int64_t>(c) * h + y) * w + x] =
            (row[x * 3 + src_channel] * scale - mean) * inv_std;
      }
    }
  }
  return out;
}

double OnnxNriqa::Score(const at::Tensor& hwc) const {
  const at::Tensor input = Preprocess(hwc);
  const int sizes[4] = {1, 3, static_cast<int>(input.size(2)), static_cast<int>(input.size(3))};
  const cv::Mat blob(4, sizes, CV_32F, input.data_ptr<float>());
  cv::Mat out;
  {
    std::lock_guard<std::mutex> lock(net_->mutex);
    try {
      net_->net.setInput(blob);
      out = net_->net.forward(output_name_).clone();
    } catch (const cv::Exception& e) {
      throw FileError(onnx_path_, std::string("OpenCV dnn forward failed: ") + e.what());
    }
  }
  WSNERF_FILE_CHECK(out.depth() == CV_32F && out.total() > 0, onnx_path_, "output '",
                    output_name_, "' is empty or not float");
  const float* v = out.ptr<float>();
  const size_t n = out.total();
  double s = 0.0;
  switch (config_.reduction) {
    case OnnxReduction::kSingle:
      WSNERF_FILE_CHECK(n == 1, config_.path, "reduction: 'single' but output '", output_name_,
                        "' has ", n, " values (choose mean, sum, min, max or first)");
      s = v[0];
      break;
    case OnnxReduction::kFirst: s = v[0]; break;
    case OnnxReduction::kMean:
    case OnnxReduction::kSum:
      for (size_t i = 0; i < n; ++i) s += v[i];
      if (config_.reduction == OnnxReduction::kMean) s /= static_cast<double>(n);
      break;
    case OnnxReduction::kMin: s = *std::min_element(v, v + n); break;
    case OnnxReduction::kMax: s = *std::max_element(v, v + n); break;
  }
  WSNERF_USER_CHECK(std::isfinite(s), "onnx metric '", config_.name, "' (", onnx_path_,
                    ") gave a non-finite score");
  return s;
}

double OnnxNriqa::Quality(const at::Tensor& hwc) const {
  const double s = Score(hwc);
  return config_.higher_is_better ? s : -s;
}

Json OnnxNriqa::Record() const {
  Json j;
  j["onnx"] = WeightsRecord(onnx_path_);
  j["config"] = WeightsRecord(config_.path);
  j["name"] = config_.name;
  j["higher_is_better"] = config_.higher_is_better;
  if (config_.AnySize()) {
    j["input_size"] = "any";
  } else {
    j["input_size"] = {config_.input_height, config_.input_width};
  }
  j["resize"] = OnnxResizeName(config_.resize);
  j["color_order"] = config_.bgr ? "BGR" : "RGB";
  j["scale"] = config_.scale;
  j["mean"] = config_.mean;
  j["std"] = config_.std_dev;
  j["output"] = output_name_;
  j["reduction"] = OnnxReductionName(config_.reduction);
  return j;
}

}  // namespace wsnerf
