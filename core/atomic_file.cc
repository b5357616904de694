#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

std::string TempPathFor(const std::string& path) {
  static std::atomic<int> counter{0};
  fs::path p(path);
  // Keep the extension so that writers choosing a format by extension (OpenImageIO) still work.
  std::string name = "." + p.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                     std::to_string(counter++) + p.extension().string();
  return (p.parent_path() / name).string();
}

void FsyncFile(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

void CreateDirectories(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  fs::create_directories(path, ec);
  WSNERF_FILE_CHECK(!ec && fs::is_directory(path), path, "cannot create folder: ", ec.message());
}

void WriteFileAtomicWith(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write) {
  fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) CreateDirectories(parent.string());
  const std::string temp = TempPathFor(path);
  try {
    write(temp);
  } catch (...) {
    std::error_code ec;
    fs::remove(temp, ec);
    throw;
  }
  FsyncFile(temp);
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::error_code ec;
    fs::remove(temp, ec);
    throw FileError(path, "cannot rename temporary file into place: " + reason);
  }
}

void WriteFileAtomic(const std::string& path, const std::string& contents) {
  WriteFileAtomicWith(path, [&](const std::string& temp) {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    WSNERF_FILE_CHECK(out.good(), temp, "cannot open for writing");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.close();
    WSNERF_FILE_CHECK(!out.fail(), temp, "write failed (disk full?)");
  });
}

std::string ReadFileToString(const std::string& path) {
  std::error_code ec;
  WSNERF_FILE_CHECK(fs::exists(path, ec), path, "file does not exist");
  WSNERF_FILE_CHECK(!fs::is_directory(path, ec), path, "is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  WSNERF_FILE_CHECK(in.good(), path, "cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  WSNERF_FILE_CHECK(!in.bad(), path, "read error");
  return buffer.str();
}

}  // namespace wsnerf
