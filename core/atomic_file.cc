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

// fsync of a written temporary; false with errno set when the data did not reach the disk
// (ENOSPC and EIO can surface only here on some file systems).
bool FsyncFile(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  const int saved = errno;
  ::close(fd);
  errno = saved;
  return ok;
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
  if (!FsyncFile(temp)) {
    const std::string reason = std::strerror(errno);
    std::error_code ec;
    fs::remove(temp, ec);
    throw FileError(path, "cannot flush the written data to disk (" + reason + "); nothing was replaced");
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::error_code ec;
    fs::remove(temp, ec);
    throw FileError(path, "cannot rename temporary file into place: " + reason);
  }
}

void WriteFileAtomic(const std::string& path, const std::string& contents) {
  WriteFileAtomicWith(path, [&](const std::string& temp) {
    // POSIX calls, so that the reason (read-only folder, disk full, quota) reaches the message.
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw FileError(path, std::string("cannot create a file in its folder (") +
                                std::strerror(errno) + ")");
    }
    size_t done = 0;
    while (done < contents.size()) {
      const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const std::string reason = n < 0 ? std::strerror(errno) : "no progress";
        ::close(fd);
        throw FileError(path, "write failed after " + std::to_string(done) + " of " +
                                  std::to_string(contents.size()) + " bytes (" + reason +
                                  "); the previous file, if any, is unchanged");
      }
      done += static_cast<size_t>(n);
    }
    if (::close(fd) != 0) {
      throw FileError(path, std::string("write failed on close (") + std::strerror(errno) +
                                "); the previous file, if any, is unchanged");
    }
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
