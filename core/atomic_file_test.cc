#include "core/atomic_file.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "core/error.h"
#include "core/image_io.h"
#include "core/json_config.h"
#include "core/npy.h"
#include "core/safetensors.h"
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

// --- full disk and read-only folders (issue 14, item 4b) -------------------------------------

// A 64 KiB tmpfs mounted on `dir` (root only); unmounted on destruction.
class SmallTmpfs {
 public:
  explicit SmallTmpfs(const std::string& dir, bool read_only = false) : dir_(dir) {
    std::filesystem::create_directories(dir);
    if (::geteuid() != 0) return;
    const std::string options = read_only ? "size=64k,ro" : "size=64k";
    mounted_ = std::system(("mount -t tmpfs -o " + options + " tmpfs '" + dir + "' 2>/dev/null").c_str()) == 0;
  }
  ~SmallTmpfs() {
    if (mounted_) (void)std::system(("umount '" + dir_ + "' 2>/dev/null").c_str());
  }
  bool mounted() const { return mounted_; }
  void Remount(const std::string& options) {
    ASSERT_EQ(std::system(("mount -o remount," + options + " '" + dir_ + "'").c_str()), 0);
  }

 private:
  std::string dir_;
  bool mounted_ = false;
};

int CountFiles(const std::string& dir) {
  int files = 0;
  for (auto& entry : std::filesystem::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  return files;
}

// `write` must throw a FileError naming `path` whose reason contains `reason`.
template <typename Write>
void ExpectWriteError(const std::string& path, const std::string& reason, const Write& write) {
  try {
    write();
    ADD_FAILURE() << path << ": the write succeeded";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), path) << e.what();
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
  }
}

TEST(AtomicFileTest, AFullDiskIsAClearErrorAndNeverACorruptFile) {
  const std::string root = testing::MakeTempDir("atomic_full");
  const std::string dir = root + "/disk";
  SmallTmpfs disk(dir);
  if (!disk.mounted()) {
    GTEST_SKIP() << "mounting a 64 KiB tmpfs needs root (mount -t tmpfs -o size=64k); not run";
  }
  const std::string path = dir + "/results.json";
  WriteFileAtomic(path, "{\"good\": true}\n");
  const std::string big(200 * 1024, 'x');
  ExpectWriteError(path, "No space left on device", [&] { WriteFileAtomic(path, big); });
  EXPECT_EQ(ReadFileToString(path), "{\"good\": true}\n");
  EXPECT_EQ(CountFiles(dir), 1) << "a temporary was left behind";
  // The writers built on it: JSON, npy, safetensors, and images through OpenImageIO.
  ExpectWriteError(path, "No space left", [&] { WriteJsonFile(path, Json{{"blob", big}}); });
  ExpectWriteError(dir + "/big.npy", "No space left", [&] { WriteNpy(dir + "/big.npy", at::rand({100000})); });
  ExpectWriteError(dir + "/w.safetensors", "No space left",
                   [&] { WriteSafetensors(dir + "/w.safetensors", {{"w", at::rand({100000})}}); });
  try {
    WriteImage(dir + "/render.png", Image{at::rand({256, 256, 3}), ColorSpace::kSrgb});
    ADD_FAILURE() << "the image write succeeded on a full disk";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/render.png") << e.what();
  }
  EXPECT_EQ(ReadFileToString(path), "{\"good\": true}\n");
  EXPECT_EQ(CountFiles(dir), 1) << "a temporary was left behind";
}

TEST(AtomicFileTest, AReadOnlyFolderIsAClearError) {
  const std::string root = testing::MakeTempDir("atomic_ro");
  const std::string dir = root + "/out";
  // As root, permission bits do not stop writes: use a read-only mount; otherwise chmod 0555.
  SmallTmpfs mount(dir);
  std::string path = dir + "/results.json";
  if (mount.mounted()) {
    WriteFileAtomic(path, "old");
    mount.Remount("ro");
  } else if (::geteuid() != 0) {
    WriteFileAtomic(path, "old");
    ::chmod(dir.c_str(), 0555);
  } else {
    GTEST_SKIP() << "running as root without mount: a read-only folder cannot be made here";
  }
  ExpectWriteError(path, "cannot create a file in its folder", [&] { WriteFileAtomic(path, "new"); });
  EXPECT_EQ(ReadFileToString(path), "old");
  try {  // the folder that cannot be made is named
    WriteFileAtomic(dir + "/sub/x.json", "x");
    ADD_FAILURE() << "wrote into a read-only folder";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/sub") << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot create folder"), std::string::npos) << e.what();
  }
  try {
    WriteImage(dir + "/render.png", Image{at::rand({8, 8, 3}), ColorSpace::kSrgb});
    ADD_FAILURE() << "the image write succeeded in a read-only folder";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/render.png") << e.what();
  }
  EXPECT_EQ(CountFiles(dir), 1);
  if (!mount.mounted()) ::chmod(dir.c_str(), 0755);
}

}  // namespace
}  // namespace wsnerf
