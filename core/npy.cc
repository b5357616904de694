#include "core/npy.h"

#include <cctype>
#include <cstring>
#include <limits>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace wsnerf {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;
constexpr size_t kMaxHeaderSize = 1 << 20;  // numpy itself limits headers to 10 kB by default

struct DtypeInfo {
  const char* descr;
  at::ScalarType type;
  size_t size;
};
const DtypeInfo kDtypes[] = {
    {"<f8", at::kDouble, 8}, {"<f4", at::kFloat, 4}, {"<i8", at::kLong, 8},
    {"<i4", at::kInt, 4},    {"|u1", at::kByte, 1},  {"<u1", at::kByte, 1},
    {"|b1", at::kBool, 1},
};

// Value of 'key' in the header dict, as the raw text up to the next top-level comma.
std::string DictValue(const std::string& header, const std::string& key, const std::string& name) {
  const std::string quoted1 = "'" + key + "'", quoted2 = "\"" + key + "\"";
  size_t pos = header.find(quoted1);
  if (pos == std::string::npos) pos = header.find(quoted2);
  WSNERF_FILE_CHECK(pos != std::string::npos, name, "npy header lacks the field '", key, "'");
  pos = header.find(':', pos);
  WSNERF_FILE_CHECK(pos != std::string::npos, name, "npy header field '", key, "' has no value");
  ++pos;
  while (pos < header.size() && std::isspace(static_cast<unsigned char>(header[pos]))) ++pos;
  size_t end = pos;
  if (end < header.size() && header[end] == '(') {
    end = header.find(')', end);
    WSNERF_FILE_CHECK(end != std::string::npos, name, "npy header field 'shape' is unterminated");
    return header.substr(pos, end - pos + 1);
  }
  while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
  std::string value = header.substr(pos, end - pos);
  while (!value.empty() && std::isspace(static_cast<unsigned char>(value.back()))) value.pop_back();
  return value;
}

std::vector<int64_t> ParseShape(const std::string& text, const std::string& name) {
  WSNERF_FILE_CHECK(text.size() >= 2 && text.front() == '(' && text.back() == ')', name,
                    "npy header field 'shape' is not a tuple: ", text);
  std::vector<int64_t> shape;
  std::string inner = text.substr(1, text.size() - 2);
  size_t i = 0;
  while (i < inner.size()) {
    while (i < inner.size() && (std::isspace(static_cast<unsigned char>(inner[i])) || inner[i] == ','))
      ++i;
    if (i >= inner.size()) break;
    WSNERF_FILE_CHECK(std::isdigit(static_cast<unsigned char>(inner[i])), name,
                      "npy header field 'shape' has a non-integer entry: ", text);
    int64_t v = 0;
    while (i < inner.size() && std::isdigit(static_cast<unsigned char>(inner[i]))) {
      WSNERF_FILE_CHECK(v < (int64_t{1} << 40), name, "npy shape entry too large: ", text);
      v = v * 10 + (inner[i] - '0');
      ++i;
    }
    shape.push_back(v);
  }
  WSNERF_FILE_CHECK(shape.size() <= 16, name, "npy shape has too many dimensions: ", text);
  return shape;
}

}  // namespace

at::Tensor ParseNpy(const std::string& bytes, const std::string& name) {
  WSNERF_FILE_CHECK(bytes.size() >= kMagicSize + 4, name, "file too short to be .npy (",
                    bytes.size(), " bytes)");
  WSNERF_FILE_CHECK(std::memcmp(bytes.data(), kMagic, kMagicSize) == 0, name,
                    "not a .npy file (wrong magic)");
  const int major = static_cast<unsigned char>(bytes[6]);
  WSNERF_FILE_CHECK(major >= 1 && major <= 3, name, "unsupported .npy format version ", major);
  size_t header_len = 0, offset = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) |
                 (static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    offset = 10;
  } else {
    WSNERF_FILE_CHECK(bytes.size() >= 12, name, "truncated .npy header");
    for (int i = 0; i < 4; ++i)
      header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    offset = 12;
  }
  WSNERF_FILE_CHECK(header_len <= kMaxHeaderSize, name, "absurd .npy header length ", header_len);
  WSNERF_FILE_CHECK(offset + header_len <= bytes.size(), name, "truncated .npy header (needs ",
                    header_len, " bytes)");
  const std::string header = bytes.substr(offset, header_len);
  const std::string descr_text = DictValue(header, "descr", name);
  const std::string order_text = DictValue(header, "fortran_order", name);
  const std::vector<int64_t> shape = ParseShape(DictValue(header, "shape", name), name);
  std::string descr = descr_text;
  if (descr.size() >= 2 && (descr.front() == '\'' || descr.front() == '"'))
    descr = descr.substr(1, descr.size() - 2);
  const DtypeInfo* dtype = nullptr;
  for (const DtypeInfo& d : kDtypes)
    if (descr == d.descr) dtype = &d;
  WSNERF_FILE_CHECK(dtype != nullptr, name, "unsupported .npy dtype '", descr,
                    "' (supported: <f8 <f4 <i8 <i4 |u1 |b1)");
  WSNERF_FILE_CHECK(order_text == "False" || order_text == "True", name,
                    "npy header field 'fortran_order' must be True or False, got ", order_text);
  const bool fortran = order_text == "True";
  size_t count = 1;
  for (int64_t d : shape) {
    WSNERF_FILE_CHECK(d == 0 || count <= std::numeric_limits<size_t>::max() / 16 / d, name,
                      "npy shape overflows");
    count *= static_cast<size_t>(d);
  }
  const size_t data_offset = offset + header_len;
  const size_t expected = count * dtype->size;
  WSNERF_FILE_CHECK(bytes.size() - data_offset == expected, name, "npy data has ",
                    bytes.size() - data_offset, " bytes, shape and dtype need ", expected);
  std::vector<int64_t> storage_shape = shape;
  if (fortran) storage_shape.assign(shape.rbegin(), shape.rend());
  at::Tensor t = at::empty(storage_shape, at::TensorOptions().dtype(dtype->type));
  if (expected > 0) std::memcpy(t.data_ptr(), bytes.data() + data_offset, expected);
  if (fortran && shape.size() > 1) {
    std::vector<int64_t> perm;
    for (int64_t i = static_cast<int64_t>(shape.size()) - 1; i >= 0; --i) perm.push_back(i);
    t = t.permute(perm).contiguous();
  }
  return t;
}

at::Tensor ReadNpy(const std::string& path) { return ParseNpy(ReadFileToString(path), path); }

std::string SerializeNpy(const at::Tensor& tensor) {
  at::Tensor t = tensor.detach().to(at::kCPU).contiguous();
  const DtypeInfo* dtype = nullptr;
  for (const DtypeInfo& d : kDtypes)
    if (d.type == t.scalar_type() && dtype == nullptr) dtype = &d;
  WSNERF_CHECK(dtype != nullptr, "WriteNpy: unsupported dtype ", t.scalar_type());
  std::string shape = "(";
  for (int64_t i = 0; i < t.dim(); ++i) {
    shape += std::to_string(t.size(i));
    if (t.dim() == 1 || i + 1 < t.dim()) shape += ",";
    if (i + 1 < t.dim()) shape += " ";
  }
  shape += ")";
  std::string header = std::string("{'descr': '") + dtype->descr +
                       "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Pad with spaces so that magic + version + length + header + '\n' is a multiple of 64.
  const size_t total = kMagicSize + 2 + 2 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic, kMagicSize);
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>((header.size() >> 8) & 0xff));
  out += header;
  out.append(static_cast<const char*>(t.data_ptr()), t.numel() * t.element_size());
  return out;
}

void WriteNpy(const std::string& path, const at::Tensor& tensor) {
  WriteFileAtomic(path, SerializeNpy(tensor));
}

}  // namespace wsnerf
