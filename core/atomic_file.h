#pragma once
// Atomic file output: write to a temporary file in the same folder, fsync, rename. A reader
// never sees a half-written file and a killed process leaves no file that looks done.

#include <functional>
#include <string>

namespace wsnerf {

void WriteFileAtomic(const std::string& path, const std::string& contents);
// For writers that need a path (e.g. OpenImageIO): `write` writes to the given temporary path,
// which is then renamed onto `path`. The temporary keeps the extension of `path`.
void WriteFileAtomicWith(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write);
// Whole file into memory; FileError when missing or unreadable.
std::string ReadFileToString(const std::string& path);
// mkdir -p; UserError naming the path on failure.
void CreateDirectories(const std::string& path);

}  // namespace wsnerf
