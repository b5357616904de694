#pragma once
// Error vocabulary. A UserError is caused by the user's input (a bad option, a malformed file) and
// makes the program exit with code 2; anything else is an internal error (exit code 1).

#include <sstream>
#include <stdexcept>
#include <string>

namespace wsnerf {

class UserError : public std::runtime_error {
 public:
  explicit UserError(const std::string& message) : std::runtime_error(message) {}
};

// Malformed or unreadable input file: the message names the path and the reason.
class FileError : public UserError {
 public:
  FileError(const std::string& path, const std::string& reason)
      : UserError(path + ": " + reason), path_(path), reason_(reason) {}
  const std::string& path() const { return path_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string path_;
  std::string reason_;
};

namespace internal {
template <typename... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}
}  // namespace internal

}  // namespace wsnerf

// Throws UserError with the streamed message when the condition does not hold.
#define WSNERF_USER_CHECK(cond, ...)                                       \
  do {                                                                     \
    if (!(cond)) throw ::wsnerf::UserError(::wsnerf::internal::StrCat(__VA_ARGS__)); \
  } while (0)

// Throws FileError(path, message) when the condition does not hold.
#define WSNERF_FILE_CHECK(cond, path, ...)                                             \
  do {                                                                                 \
    if (!(cond)) throw ::wsnerf::FileError((path), ::wsnerf::internal::StrCat(__VA_ARGS__)); \
  } while (0)

// Internal invariant: std::logic_error (exit code 1).
#define WSNERF_CHECK(cond, ...)                                                          \
  do {                                                                                   \
    if (!(cond))                                                                         \
      throw std::logic_error(::wsnerf::internal::StrCat(__FILE__, ":", __LINE__, ": ",   \
                                                        __VA_ARGS__));                   \
  } while (0)
