#pragma once
// Progress reporter: step, percent, rate, ETA and free-form fields. Redraws one line on a
// terminal, prints plain lines (at most one per `min_interval_s`) when stdout is not a terminal.

#include <chrono>
#include <cstdio>
#include <string>

namespace wsnerf {

class Progress {
 public:
  Progress(std::string label, int64_t total, std::string unit = "it", FILE* out = stdout);
  // Sets the current step (absolute) and an optional suffix such as "loss 0.012 psnr 24.1".
  void Update(int64_t step, const std::string& fields = "");
  void Finish(const std::string& fields = "");
  double ElapsedSeconds() const;
  // The line that would be printed for the given state (for tests).
  static std::string FormatLine(const std::string& label, int64_t step, int64_t total,
                                double elapsed_s, const std::string& unit,
                                const std::string& fields);
  double min_interval_s = 5.0;

 private:
  std::string label_, unit_;
  int64_t total_;
  FILE* out_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_print_;
  bool printed_ = false;
};

std::string FormatDuration(double seconds);  // "1h02m", "3m05s", "12.3s"

}  // namespace wsnerf
