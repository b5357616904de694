#include "core/mat_file.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

std::vector<double> ReadCsvNumbers(const std::string& path) {
  std::ifstream in(path);
  std::vector<double> values;
  std::string line, cell;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    while (std::getline(row, cell, ',')) {
      if (!cell.empty()) values.push_back(std::stod(cell));
    }
  }
  return values;
}

TEST(MatFileTest, NiqeModelMatchesTheCsvToFullPrecision) {
  const std::string mat = testing::SharedData("niqe/modelparameters.mat");
  ASSERT_TRUE(std::filesystem::exists(mat)) << mat;
  std::vector<std::string> names = ListMatVariables(mat);
  EXPECT_NE(std::find(names.begin(), names.end(), "mu_prisparam"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "cov_prisparam"), names.end());

  Eigen::MatrixXd mu = ReadMatMatrix(mat, "mu_prisparam");
  ASSERT_EQ(mu.rows(), 1);
  ASSERT_EQ(mu.cols(), 36);
  Eigen::MatrixXd cov = ReadMatMatrix(mat, "cov_prisparam");
  ASSERT_EQ(cov.rows(), 36);
  ASSERT_EQ(cov.cols(), 36);
  EXPECT_DOUBLE_EQ(mu(0, 0), 2.6013136801541448);

  const std::vector<double> mu_csv = ReadCsvNumbers(testing::SharedData("niqe/mu_prisparam.csv"));
  const std::vector<double> cov_csv = ReadCsvNumbers(testing::SharedData("niqe/cov_prisparam.csv"));
  ASSERT_EQ(mu_csv.size(), 36u);
  ASSERT_EQ(cov_csv.size(), 36u * 36u);
  for (int i = 0; i < 36; ++i) EXPECT_EQ(mu(0, i), mu_csv[i]) << i;
  for (int r = 0; r < 36; ++r)
    for (int c = 0; c < 36; ++c) EXPECT_EQ(cov(r, c), cov_csv[r * 36 + c]) << r << "," << c;
}

TEST(MatFileTest, MissingVariablesAndBadFilesAreErrors) {
  const std::string mat = testing::SharedData("niqe/modelparameters.mat");
  EXPECT_THROW(ReadMatMatrix(mat, "no_such_var"), FileError);
  EXPECT_THROW(ReadMatMatrix("/nonexistent.mat", "mu"), FileError);
  const std::string dir = testing::MakeTempDir("mat");
  WriteFileAtomic(dir + "/junk.mat", std::string(300, 'j'));
  EXPECT_THROW(ReadMatMatrix(dir + "/junk.mat", "mu"), FileError);
  WriteFileAtomic(dir + "/empty.mat", "");
  EXPECT_THROW(ListMatVariables(dir + "/empty.mat"), FileError);
  const std::string bytes = ReadFileToString(mat);
  WriteFileAtomic(dir + "/cut.mat", bytes.substr(0, bytes.size() / 3));
  EXPECT_THROW(ReadMatMatrix(dir + "/cut.mat", "cov_prisparam"), FileError);
  std::filesystem::remove_all(dir);
}

// A MAT v5 file with one real double matrix, built by hand; `name_bytes` overrides the declared
// size of the name sub-element.
std::string U32(uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
std::string Element(uint32_t type, const std::string& payload, int64_t declared = -1) {
  std::string e = U32(type) + U32(static_cast<uint32_t>(declared >= 0 ? declared : payload.size())) + payload;
  e.append((8 - payload.size() % 8) % 8, '\0');
  return e;
}
std::string MatrixElement(const std::string& name, uint32_t rows, uint32_t cols,
                          const std::vector<double>& values, int64_t name_bytes = -1) {
  std::string body = Element(6, U32(6) + U32(0));
  body += Element(5, U32(rows) + U32(cols));
  body += Element(1, name, name_bytes);
  body += Element(9, std::string(reinterpret_cast<const char*>(values.data()), values.size() * 8));
  return Element(14, body);
}
std::string MatHeader() {
  std::string header = "MATLAB 5.0 MAT-file, mat_file_test";
  header.resize(116, ' ');
  return header + std::string(8, '\0') + std::string("\x00\x01", 2) + "IM";
}
std::string Compressed(const std::string& element) {
  uLongf size = compressBound(element.size());
  std::string out(size, '\0');
  EXPECT_EQ(compress(reinterpret_cast<Bytef*>(out.data()), &size,
                     reinterpret_cast<const Bytef*>(element.data()), element.size()), Z_OK);
  out.resize(size);
  return U32(15) + U32(static_cast<uint32_t>(out.size())) + out;
}

TEST(MatFileTest, HandBuiltFilesReadPlainAndCompressed) {
  const std::string dir = testing::MakeTempDir("mat_built");
  const std::string element = MatrixElement("mu_prisparam", 1, 3, {1, 2, 3});
  WriteFileAtomic(dir + "/plain.mat", MatHeader() + element);
  WriteFileAtomic(dir + "/zip.mat", MatHeader() + Compressed(element));
  for (const char* name : {"/plain.mat", "/zip.mat"}) {
    Eigen::MatrixXd m = ReadMatMatrix(dir + name, "mu_prisparam");
    ASSERT_EQ(m.rows(), 1);
    ASSERT_EQ(m.cols(), 3);
    EXPECT_EQ(m(0, 2), 3.0);
  }
  std::filesystem::remove_all(dir);
}

// Regressions found by core/mat_file_fuzz.cc: libmatio allocated what a sub-element declared
// (a 2 GB variable name from a 328-byte file; out of memory) before reading it.
TEST(MatFileTest, SizesDeclaredInsideAVariableMustFitIt) {
  const std::string dir = testing::MakeTempDir("mat_hostile");
  auto expect_refused = [&](const std::string& file, const std::string& bytes, const std::string& reason) {
    WriteFileAtomic(dir + "/" + file, bytes);
    try {
      (void)ListMatVariables(dir + "/" + file);
      ADD_FAILURE() << file << ": accepted";
    } catch (const FileError& e) {
      EXPECT_EQ(e.path(), dir + "/" + file);
      EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
  };
  // The fuzzer's input: the name sub-element declares 0x8000000d bytes.
  expect_refused("name.mat", MatHeader() + MatrixElement("mu_prisparam", 1, 3, {1, 2, 3}, 0x8000000d),
                 "declares 2147483661 bytes");
  expect_refused("name_zip.mat",
                 MatHeader() + Compressed(MatrixElement("mu_prisparam", 1, 3, {1, 2, 3}, 0x8000000d)),
                 "declares 2147483661 bytes");
  // Dimensions that claim far more elements than the variable has bytes.
  expect_refused("dims.mat", MatHeader() + MatrixElement("mu_prisparam", 100000, 100000, {1, 2, 3}),
                 "declares 10000000000 elements");
  // The fuzzer's timeout: no MATLAB header, so matio read it as a level 4 file whose first words
  // (" by ") are a matrix of 544815648 rows, and memset that much.
  std::string v4 = std::string(4, '\0') + " by fuzz/make_seeds.py";
  v4.resize(352, ' ');
  expect_refused("v4.mat", v4, "level 4 MAT files are not supported");
  // A compressed variable that is not valid zlib data.
  expect_refused("zlib.mat", MatHeader() + U32(15) + U32(16) + std::string(16, 'z'), "corrupt");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
