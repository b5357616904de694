#include "core/safetensors.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/sha256.h"

namespace wsnerf {
namespace {

constexpr uint64_t kMaxHeaderSize = 100ull << 20;  // the reference implementation's limit

struct Dtype {
  const char* name;
  at::ScalarType type;
  size_t size;
};
const Dtype kDtypes[] = {
    {"F64", at::kDouble, 8}, {"F32", at::kFloat, 4}, {"F16", at::kHalf, 2},
    {"BF16", at::kBFloat16, 2}, {"I64", at::kLong, 8}, {"I32", at::kInt, 4},
    {"I16", at::kShort, 2}, {"I8", at::kChar, 1}, {"U8", at::kByte, 1}, {"BOOL", at::kBool, 1},
};

const Dtype* FindDtype(const std::string& name) {
  for (const Dtype& d : kDtypes)
    if (name == d.name) return &d;
  return nullptr;
}
const Dtype* FindDtype(at::ScalarType type) {
  for (const Dtype& d : kDtypes)
    if (type == d.type) return &d;
  return nullptr;
}

struct Entry {
  std::string name;
  const Dtype* dtype;
  std::vector<int64_t> shape;
  uint64_t begin, end;
};

}  // namespace

const at::Tensor& SafetensorsFile::Get(const std::string& name,
                                       at::IntArrayRef expected_shape) const {
  auto it = tensors.find(name);
  WSNERF_FILE_CHECK(it != tensors.end(), path, "missing tensor '", name, "'");
  if (!expected_shape.empty()) {
    WSNERF_FILE_CHECK(it->second.sizes() == expected_shape, path, "tensor '", name, "' has shape ",
                      it->second.sizes(), ", expected ", expected_shape);
  }
  return it->second;
}

SafetensorsFile ParseSafetensors(const std::string& bytes, const std::string& name) {
  WSNERF_FILE_CHECK(bytes.size() >= 8, name, "file too short to be safetensors (", bytes.size(),
                    " bytes)");
  uint64_t header_size = 0;
  for (int i = 0; i < 8; ++i)
    header_size |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[i])) << (8 * i);
  WSNERF_FILE_CHECK(header_size <= kMaxHeaderSize, name, "absurd safetensors header length ",
                    header_size);
  WSNERF_FILE_CHECK(header_size <= bytes.size() - 8, name, "truncated safetensors header (needs ",
                    header_size, " bytes, file has ", bytes.size() - 8, ")");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + header_size);
  } catch (const nlohmann::json::parse_error& e) {
    throw FileError(name, std::string("safetensors header is not valid JSON: ") + e.what());
  } catch (const nlohmann::json::out_of_range& e) {  // a number beyond double range (1e999)
    throw FileError(name, std::string("safetensors header has a number out of range: ") + e.what());
  }
  WSNERF_FILE_CHECK(header.is_object(), name, "safetensors header is not a JSON object");
  const uint64_t data_size = bytes.size() - 8 - header_size;
  SafetensorsFile file;
  file.path = name;
  std::vector<Entry> entries;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& key = it.key();
    const nlohmann::json& v = it.value();
    if (key == "__metadata__") {
      WSNERF_FILE_CHECK(v.is_object(), name, "__metadata__ must be an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        WSNERF_FILE_CHECK(m.value().is_string(), name, "__metadata__.", m.key(),
                          " must be a string");
        file.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    WSNERF_FILE_CHECK(v.is_object() && v.contains("dtype") && v.contains("shape") &&
                          v.contains("data_offsets"),
                      name, "tensor '", key, "' needs dtype, shape and data_offsets");
    WSNERF_FILE_CHECK(v["dtype"].is_string(), name, "tensor '", key, "': dtype must be a string");
    Entry e{key, FindDtype(v["dtype"].get<std::string>()), {}, 0, 0};
    WSNERF_FILE_CHECK(e.dtype != nullptr, name, "tensor '", key, "': unsupported dtype ",
                      v["dtype"].dump());
    WSNERF_FILE_CHECK(v["shape"].is_array(), name, "tensor '", key, "': shape must be an array");
    uint64_t numel = 1;
    for (const auto& d : v["shape"]) {
      WSNERF_FILE_CHECK(d.is_number_unsigned(), name, "tensor '", key,
                        "': shape entries must be non-negative integers");
      const uint64_t dim = d.get<uint64_t>();
      WSNERF_FILE_CHECK(dim == 0 || numel <= (std::numeric_limits<uint64_t>::max() >> 4) / dim,
                        name, "tensor '", key, "': shape overflows");
      numel *= dim;
      e.shape.push_back(static_cast<int64_t>(dim));
    }
    const auto& off = v["data_offsets"];
    WSNERF_FILE_CHECK(off.is_array() && off.size() == 2 && off[0].is_number_unsigned() &&
                          off[1].is_number_unsigned(),
                      name, "tensor '", key, "': data_offsets must be [begin, end]");
    e.begin = off[0].get<uint64_t>();
    e.end = off[1].get<uint64_t>();
    WSNERF_FILE_CHECK(e.begin <= e.end && e.end <= data_size, name, "tensor '", key,
                      "': data_offsets [", e.begin, ", ", e.end, "] out of bounds (data is ",
                      data_size, " bytes)");
    WSNERF_FILE_CHECK(e.end - e.begin == numel * e.dtype->size, name, "tensor '", key,
                      "': data_offsets span ", e.end - e.begin, " bytes, dtype and shape need ",
                      numel * e.dtype->size);
    entries.push_back(std::move(e));
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.begin < b.begin || (a.begin == b.begin && a.end < b.end); });
  uint64_t expected_begin = 0;
  for (const Entry& e : entries) {
    WSNERF_FILE_CHECK(e.begin == expected_begin, name, "tensor '", e.name,
                      "': offsets are not contiguous (begins at ", e.begin, ", expected ",
                      expected_begin, ")");
    expected_begin = e.end;
  }
  WSNERF_FILE_CHECK(expected_begin == data_size, name, "data section has ",
                    data_size - expected_begin, " trailing bytes not covered by any tensor");
  const char* data = bytes.data() + 8 + header_size;
  for (const Entry& e : entries) {
    at::Tensor t = at::empty(e.shape, at::TensorOptions().dtype(e.dtype->type));
    if (e.end > e.begin) std::memcpy(t.data_ptr(), data + e.begin, e.end - e.begin);
    file.tensors[e.name] = t;
  }
  file.sha256 = Sha256Hex(bytes);
  return file;
}

SafetensorsFile ReadSafetensors(const std::string& path) {
  return ParseSafetensors(ReadFileToString(path), path);
}

std::string SerializeSafetensors(const std::map<std::string, at::Tensor>& tensors,
                                 const std::map<std::string, std::string>& metadata) {
  nlohmann::json header = nlohmann::json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::string data;
  for (const auto& [name, tensor] : tensors) {
    at::Tensor t = tensor.detach().to(at::kCPU).contiguous();
    const Dtype* dtype = FindDtype(t.scalar_type());
    WSNERF_CHECK(dtype != nullptr, "safetensors: unsupported dtype for '", name, "'");
    const size_t nbytes = t.numel() * t.element_size();
    header[name] = {{"dtype", dtype->name},
                    {"shape", t.sizes().vec()},
                    {"data_offsets", {data.size(), data.size() + nbytes}}};
    data.append(static_cast<const char*>(t.data_ptr()), nbytes);
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // keeps the data 8-byte aligned
  std::string out(8, '\0');
  const uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + text + data;
}

void WriteSafetensors(const std::string& path, const std::map<std::string, at::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata) {
  WriteFileAtomic(path, SerializeSafetensors(tensors, metadata));
}

}  // namespace wsnerf
