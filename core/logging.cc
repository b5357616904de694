#include "core/logging.h"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <mutex>

namespace wsnerf {
namespace {

std::mutex g_mutex;
LogLevel g_level = LogLevel::kInfo;
std::ofstream g_file;

const char* LevelTag(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return "D";
    case LogLevel::kInfo: return "I";
    case LogLevel::kWarning: return "W";
    case LogLevel::kError: return "E";
  }
  return "?";
}

}  // namespace

void SetLogLevel(LogLevel level) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_level = level;
}

LogLevel GetLogLevel() {
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_level;
}

void SetLogFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_file.is_open()) g_file.close();
  if (!path.empty()) g_file.open(path, std::ios::app);
}

void LogMessage(LogLevel level, const std::string& message) {
  std::lock_guard<std::mutex> lock(g_mutex);
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%H:%M:%S", std::localtime(&now));
  if (g_file.is_open()) {
    g_file << stamp << " " << LevelTag(level) << " " << message << "\n";
    g_file.flush();
  }
  if (level < g_level) return;
  std::fprintf(stderr, "%s %s %s\n", stamp, LevelTag(level), message.c_str());
}

}  // namespace wsnerf
