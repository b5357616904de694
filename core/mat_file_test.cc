#include "core/mat_file.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace wsnerf
