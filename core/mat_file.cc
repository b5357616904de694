#include "core/mat_file.h"

#include <matio.h>
#include <zlib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>

#include "core/error.h"

namespace wsnerf {
namespace {

struct MatCloser {
  void operator()(mat_t* mat) const { Mat_Close(mat); }
};
struct VarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatPtr = std::unique_ptr<mat_t, MatCloser>;
using VarPtr = std::unique_ptr<matvar_t, VarFreer>;

// matio trusts the sizes a file declares: a truncated file is read past its end and a hostile
// one makes it allocate what a size field claims (a 2 GB variable name from a 300-byte file).
// So the MAT v5 framing is validated first, down to the sub-elements of every variable: the
// 128-byte header, then elements whose declared sizes fit in what holds them; compressed
// variables are inflated (with a cap) and validated the same way; a numeric, char, cell or
// struct array may not declare more elements than its bytes can hold.
constexpr uint64_t kMaxInflatedBytes = uint64_t{1} << 28;  // 256 MiB per compressed variable
constexpr int kMaxNesting = 16;

constexpr uint32_t kMiInt32 = 5, kMiUint32 = 6, kMiMatrix = 14, kMiCompressed = 15;
constexpr uint32_t kMxSparseClass = 5;

class MatFraming {
 public:
  MatFraming(const std::string& path, bool little) : path_(path), little_(little) {}

  uint32_t U32(const unsigned char* at) const {
    return little_ ? (uint32_t{at[0]} | uint32_t{at[1]} << 8 | uint32_t{at[2]} << 16 |
                      uint32_t{at[3]} << 24)
                   : (uint32_t{at[3]} | uint32_t{at[2]} << 8 | uint32_t{at[1]} << 16 |
                      uint32_t{at[0]} << 24);
  }

  // Top-level elements of [begin, end) (file offsets start at `base` for messages).
  void TopLevel(const unsigned char* data, uint64_t size, uint64_t base) {
    uint64_t offset = 0;
    while (offset < size) {
      WSNERF_FILE_CHECK(offset + 8 <= size, path_, "truncated MAT element header at byte ",
                        base + offset);
      const uint32_t type = U32(data + offset);
      WSNERF_FILE_CHECK((type >> 16) == 0, path_, "MAT variable at byte ", base + offset,
                        " is a small data element, not a matrix");
      const uint64_t nbytes = U32(data + offset + 4);
      WSNERF_FILE_CHECK(nbytes <= size - offset - 8, path_, "truncated MAT file: element at byte ",
                        base + offset, " declares ", nbytes, " bytes, file has ",
                        size - offset - 8);
      const unsigned char* payload = data + offset + 8;
      if (type == kMiCompressed) {
        const std::string inflated = Inflate(payload, nbytes, base + offset);
        TopLevelInflated(inflated, base + offset);
      } else if (type == kMiMatrix) {
        Matrix(payload, nbytes, base + offset, 0);
      }
      offset += 8 + nbytes;
      if (type != kMiCompressed) offset = (offset + 7) / 8 * 8;  // uncompressed: 8-byte aligned
    }
  }

 private:
  void TopLevelInflated(const std::string& bytes, uint64_t at) {
    const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
    WSNERF_FILE_CHECK(bytes.size() >= 8, path_, "compressed MAT variable at byte ", at,
                      " inflates to ", bytes.size(), " bytes, too few for an element");
    const uint32_t type = U32(data);
    const uint64_t nbytes = U32(data + 4);
    WSNERF_FILE_CHECK(type == kMiMatrix, path_, "compressed MAT variable at byte ", at,
                      " holds element type ", type, ", expected a matrix");
    WSNERF_FILE_CHECK(nbytes <= bytes.size() - 8, path_, "compressed MAT variable at byte ", at,
                      " declares ", nbytes, " bytes, inflates to ", bytes.size() - 8);
    Matrix(data + 8, nbytes, at, 0);
  }

  // The sub-elements of a miMATRIX payload: array flags, dimensions, name, then data or
  // nested matrices (cells, struct fields).
  void Matrix(const unsigned char* data, uint64_t size, uint64_t at, int depth) {
    WSNERF_FILE_CHECK(depth < kMaxNesting, path_, "MAT variable at byte ", at, " nests deeper than ",
                      kMaxNesting, " levels");
    uint64_t offset = 0;
    int index = 0;
    uint32_t class_type = 0;
    uint64_t numel = 1;
    while (offset < size) {
      WSNERF_FILE_CHECK(offset + 8 <= size, path_, "MAT variable at byte ", at,
                        ": truncated sub-element header");
      const uint32_t word = U32(data + offset);
      uint32_t type = word, nbytes = 0, header = 8;
      if ((word >> 16) != 0) {  // small data element: 4 bytes of data in the tag itself
        type = word & 0xffff;
        nbytes = word >> 16;
        header = 4;
        WSNERF_FILE_CHECK(nbytes <= 4, path_, "MAT variable at byte ", at,
                          ": small data element declares ", nbytes, " bytes");
      } else {
        nbytes = U32(data + offset + 4);
        WSNERF_FILE_CHECK(nbytes <= size - offset - 8, path_, "MAT variable at byte ", at,
                          ": sub-element ", index, " declares ", nbytes, " bytes, ",
                          size - offset - 8, " remain");
      }
      const unsigned char* payload = data + offset + header;
      if (index == 0 && nbytes >= 4 && (type == kMiUint32 || type == kMiInt32)) {
        class_type = U32(payload) & 0xff;
      }
      if (index == 1) {
        WSNERF_FILE_CHECK(type == kMiInt32 && nbytes % 4 == 0 && nbytes >= 8, path_,
                          "MAT variable at byte ", at, ": malformed dimensions");
        for (uint32_t k = 0; k < nbytes; k += 4) {
          const uint64_t d = U32(payload + k);
          WSNERF_FILE_CHECK(d < (uint64_t{1} << 31) && (d == 0 || numel <= (uint64_t{1} << 40) / d),
                            path_, "MAT variable at byte ", at, ": dimensions overflow");
          numel *= d;
        }
        // Each element of a numeric, char, cell or struct array takes at least one byte.
        WSNERF_FILE_CHECK(class_type == kMxSparseClass || numel <= size, path_,
                          "MAT variable at byte ", at, " declares ", numel, " elements in ", size,
                          " bytes");
      }
      if (type == kMiMatrix && header == 8) Matrix(payload, nbytes, at, depth + 1);
      offset += header + nbytes;
      offset = (offset + 7) / 8 * 8;
      ++index;
    }
  }

  std::string Inflate(const unsigned char* data, uint64_t size, uint64_t at) const {
    z_stream stream{};
    WSNERF_FILE_CHECK(inflateInit(&stream) == Z_OK, path_, "cannot initialise zlib");
    std::string out;
    stream.next_in = const_cast<unsigned char*>(data);
    stream.avail_in = static_cast<uInt>(std::min<uint64_t>(size, std::numeric_limits<uInt>::max()));
    unsigned char buffer[1 << 15];
    int status = Z_OK;
    while (status == Z_OK) {
      stream.next_out = buffer;
      stream.avail_out = sizeof(buffer);
      status = inflate(&stream, Z_NO_FLUSH);
      out.append(reinterpret_cast<const char*>(buffer), sizeof(buffer) - stream.avail_out);
      if (out.size() > kMaxInflatedBytes) break;
      if (status == Z_BUF_ERROR && stream.avail_in == 0) break;  // input ended early
    }
    inflateEnd(&stream);
    WSNERF_FILE_CHECK(out.size() <= kMaxInflatedBytes, path_, "compressed MAT variable at byte ", at,
                      " inflates to more than ", kMaxInflatedBytes, " bytes");
    WSNERF_FILE_CHECK(status == Z_STREAM_END || (status == Z_BUF_ERROR && out.size() >= 8), path_,
                      "compressed MAT variable at byte ", at, " is corrupt (zlib status ", status, ")");
    return out;
  }

  std::string path_;
  bool little_;
};

void CheckV5Framing(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  WSNERF_FILE_CHECK(in.good(), path, "cannot open MAT file");
  in.seekg(0, std::ios::end);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  WSNERF_FILE_CHECK(size >= 128, path, "too small to be a MAT file (", size, " bytes)");
  std::string bytes(size, '\0');
  in.seekg(0);
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  WSNERF_FILE_CHECK(static_cast<uint64_t>(in.gcount()) == size, path, "read error");
  const bool little = bytes[126] == 'I' && bytes[127] == 'M';
  const bool big = bytes[126] == 'M' && bytes[127] == 'I';
  // Level 4 files have no such header; matio would read one from any file whose first bytes
  // look like a v4 matrix header and allocate what they declare (a fuzzer timeout): refused.
  WSNERF_FILE_CHECK(little || big, path,
                    "not a MAT file of version 5, 6, 7 or 7.3 (no MATLAB header; level 4 MAT "
                    "files are not supported)");
  const unsigned char* v = reinterpret_cast<const unsigned char*>(bytes.data()) + 124;
  const unsigned version = little ? (v[0] | v[1] << 8) : (v[1] | v[0] << 8);
  if (version == 0x0200) return;  // v7.3: an HDF5 file after the header, read by matio's HDF5
  WSNERF_FILE_CHECK(version == 0x0100, path, "unknown MAT header version 0x", std::hex, version);
  MatFraming framing(path, little);
  framing.TopLevel(reinterpret_cast<const unsigned char*>(bytes.data()) + 128, size - 128, 128);
}

MatPtr OpenMat(const std::string& path) {
  std::error_code ec;
  WSNERF_FILE_CHECK(std::filesystem::is_regular_file(path, ec), path, "MAT file does not exist");
  CheckV5Framing(path);
  MatPtr mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  WSNERF_FILE_CHECK(mat != nullptr, path, "not a readable MATLAB MAT file");
  return mat;
}

}  // namespace

std::vector<std::string> ListMatVariables(const std::string& path) {
  MatPtr mat = OpenMat(path);
  std::vector<std::string> names;
  while (true) {
    VarPtr var(Mat_VarReadNextInfo(mat.get()));
    if (!var) break;
    if (var->name != nullptr) names.emplace_back(var->name);
  }
  return names;
}

Eigen::MatrixXd ReadMatMatrix(const std::string& path, const std::string& name) {
  MatPtr mat = OpenMat(path);
  VarPtr var(Mat_VarRead(mat.get(), name.c_str()));
  WSNERF_FILE_CHECK(var != nullptr, path, "variable '", name, "' not found or unreadable");
  WSNERF_FILE_CHECK(var->rank == 2, path, "variable '", name, "' has rank ", var->rank,
                    ", expected a 2-D matrix");
  WSNERF_FILE_CHECK(!var->isComplex, path, "variable '", name, "' is complex");
  WSNERF_FILE_CHECK(var->class_type == MAT_C_DOUBLE && var->data_type == MAT_T_DOUBLE, path,
                    "variable '", name, "' is not a double matrix");
  const auto rows = static_cast<Eigen::Index>(var->dims[0]);
  const auto cols = static_cast<Eigen::Index>(var->dims[1]);
  WSNERF_FILE_CHECK(var->data != nullptr || rows * cols == 0, path, "variable '", name,
                    "' has no data");
  WSNERF_FILE_CHECK(var->nbytes == static_cast<size_t>(rows * cols) * sizeof(double), path,
                    "variable '", name, "' has ", var->nbytes, " bytes for ", rows, "x", cols);
  // MATLAB stores column-major, as Eigen does by default.
  Eigen::MatrixXd out =
      Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(var->data), rows, cols);
  return out;
}

}  // namespace wsnerf
