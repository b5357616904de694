#include "core/mat_file.h"

#include <matio.h>

#include <filesystem>
#include <fstream>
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

// matio accepts some empty or truncated files silently; check the MAT v5 framing first: a
// 128-byte header, then top-level elements whose declared sizes must fit in the file.
void CheckV5Framing(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  WSNERF_FILE_CHECK(in.good(), path, "cannot open MAT file");
  in.seekg(0, std::ios::end);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  WSNERF_FILE_CHECK(size >= 128, path, "too small to be a MAT file (", size, " bytes)");
  char header[128];
  in.seekg(0);
  in.read(header, 128);
  const bool little = header[126] == 'I' && header[127] == 'M';
  const bool big = header[126] == 'M' && header[127] == 'I';
  if (!little && !big) return;  // not v5 (v4 or v7.3/HDF5): matio validates those itself
  uint64_t offset = 128;
  while (offset < size) {
    WSNERF_FILE_CHECK(offset + 8 <= size, path, "truncated MAT element header at byte ", offset);
    unsigned char tag[8];
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(reinterpret_cast<char*>(tag), 8);
    auto u32 = [&](int at) {
      return little ? (uint32_t{tag[at]} | uint32_t{tag[at + 1]} << 8 | uint32_t{tag[at + 2]} << 16 |
                       uint32_t{tag[at + 3]} << 24)
                    : (uint32_t{tag[at + 3]} | uint32_t{tag[at + 2]} << 8 |
                       uint32_t{tag[at + 1]} << 16 | uint32_t{tag[at]} << 24);
    };
    const uint32_t type = u32(0);
    if ((type >> 16) != 0) {  // small data element: 4 bytes of data in the tag itself
      offset += 8;
      continue;
    }
    const uint64_t nbytes = u32(4);
    WSNERF_FILE_CHECK(offset + 8 + nbytes <= size, path, "truncated MAT file: element at byte ",
                      offset, " declares ", nbytes, " bytes, file has ", size - offset - 8);
    offset += 8 + nbytes;
    if (type != 15) offset = (offset + 7) / 8 * 8;  // uncompressed elements are 8-byte aligned
  }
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
