#include "core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

TEST(AtomicFileTest, WritesReplaceAndLeaveNoTemporaries) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string path = dir + "/sub/results.json";
  WriteFileAtomic(path, "first");
  WriteFileAtomic(path, "second");
  EXPECT_EQ(ReadFileToString(path), "second");
  int files = 0;
  for (auto& entry : std::filesystem::directory_iterator(dir + "/sub")) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
  std::filesystem::remove_all(dir);
}

TEST(AtomicFileTest, AFailedWriteKeepsTheOldFile) {
  const std::string dir = testing::MakeTempDir("atomic_fail");
  const std::string path = dir + "/done.txt";
  WriteFileAtomic(path, "good");
  EXPECT_THROW(WriteFileAtomicWith(path, [](const std::string& temp) {
                 WriteFileAtomic(temp, "partial");
                 throw std::runtime_error("killed halfway");
               }),
               std::runtime_error);
  EXPECT_EQ(ReadFileToString(path), "good");
  int files = 0;
  for (auto& entry : std::filesystem::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
  std::filesystem::remove_all(dir);
}

TEST(AtomicFileTest, ReadErrorsNameThePath) {
  try {
    ReadFileToString("/nonexistent/file.txt");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), "/nonexistent/file.txt");
  }
  EXPECT_THROW(ReadFileToString("/tmp"), FileError);
}

}  // namespace
}  // namespace wsnerf
