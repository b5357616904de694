#include "core/progress.h"

#include <unistd.h>

#include <cmath>

#include <fmt/format.h>

namespace wsnerf {

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60) return fmt::format("{:.1f}s", seconds);
  const int64_t s = static_cast<int64_t>(std::llround(seconds));
  if (s < 3600) return fmt::format("{}m{:02d}s", s / 60, s % 60);
  return fmt::format("{}h{:02d}m", s / 3600, (s % 3600) / 60);
}

Progress::Progress(std::string label, int64_t total, std::string unit, FILE* out)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), out_(out),
      tty_(out != nullptr && ::isatty(::fileno(out))),
      start_(std::chrono::steady_clock::now()), last_print_(start_) {}

double Progress::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Progress::FormatLine(const std::string& label, int64_t step, int64_t total,
                                 double elapsed_s, const std::string& unit,
                                 const std::string& fields) {
  const double rate = elapsed_s > 0 ? step / elapsed_s : 0.0;
  std::string line = fmt::format("{} {}/{}", label, step, total);
  if (total > 0) line += fmt::format(" ({:.0f}%)", 100.0 * step / total);
  line += fmt::format(" {:.1f} {}/s", rate, unit);
  if (total > 0 && step > 0 && step < total) {
    line += " ETA " + FormatDuration((total - step) / rate);
  } else {
    line += " elapsed " + FormatDuration(elapsed_s);
  }
  if (!fields.empty()) line += " | " + fields;
  return line;
}

void Progress::Update(int64_t step, const std::string& fields) {
  if (out_ == nullptr) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  // Terminals redraw often; logs get a line every min_interval_s at most.
  if (printed_ && since < (tty_ ? 0.2 : min_interval_s)) return;
  last_print_ = now;
  printed_ = true;
  const std::string line = FormatLine(label_, step, total_, ElapsedSeconds(), unit_, fields);
  if (tty_) {
    std::fprintf(out_, "\r\033[K%s", line.c_str());
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
}

void Progress::Finish(const std::string& fields) {
  if (out_ == nullptr) return;
  const std::string line = FormatLine(label_, total_, total_, ElapsedSeconds(), unit_, fields);
  std::fprintf(out_, tty_ ? "\r\033[K%s\n" : "%s\n", line.c_str());
  std::fflush(out_);
}

}  // namespace wsnerf
