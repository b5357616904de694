#include "reports/matrix_progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>

#include <fmt/format.h>

#include "core/json_config.h"
#include "core/progress.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
constexpr size_t kTailBytes = 16384;  // telemetry lines are ~0.5 KB
constexpr int kRateRecords = 5;       // rays/s: mean of the last few records

std::string Rays(double per_s) {
  if (!(per_s > 0)) return "- rays/s";
  if (per_s >= 1e6) return fmt::format("{:.2f}M rays/s", per_s / 1e6);
  if (per_s >= 1e3) return fmt::format("{:.1f}k rays/s", per_s / 1e3);
  return fmt::format("{:.0f} rays/s", per_s);
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return kUnknown;
  double sum = 0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

}  // namespace

std::optional<TelemetrySnapshot> ReadTelemetryTail(
    const std::string& path, std::optional<fs::file_time_type> not_before) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec || size == 0) return std::nullopt;
  if (not_before) {
    const auto written = fs::last_write_time(path, ec);
    if (ec || written < *not_before) return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  const size_t offset = size > kTailBytes ? size - kTailBytes : 0;
  in.seekg(static_cast<std::streamoff>(offset));
  std::string tail(size - offset, '\0');
  in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  tail.resize(static_cast<size_t>(in.gcount()));
  std::vector<std::string> lines;
  size_t begin = 0;
  if (offset > 0) {  // the first piece is the end of a line cut by the offset
    begin = tail.find('\n');
    begin = begin == std::string::npos ? tail.size() : begin + 1;
  }
  while (begin < tail.size()) {
    size_t end = tail.find('\n', begin);
    if (end == std::string::npos) end = tail.size();  // maybe half written: parsed below
    lines.push_back(tail.substr(begin, end - begin));
    begin = end + 1;
  }
  std::optional<TelemetrySnapshot> snapshot;
  std::vector<double> rates;
  for (auto it = lines.rbegin(); it != lines.rend() && rates.size() < kRateRecords; ++it) {
    const Json record = Json::parse(*it, nullptr, /*allow_exceptions=*/false);
    if (record.is_discarded() || !record.is_object() || record.contains("event") ||
        !record.contains("step") || !record["step"].is_number()) {
      continue;
    }
    const int64_t step = record["step"].get<int64_t>();
    if (!snapshot) {
      snapshot = TelemetrySnapshot{};
      snapshot->step = step;
      const auto seconds = record.find("train_seconds");
      if (seconds != record.end() && seconds->is_number()) snapshot->train_seconds = *seconds;
    }
    const auto rate = record.find("rays_per_s");
    if (step > 0 && rate != record.end() && rate->is_number() && rate->get<double>() > 0)
      rates.push_back(rate->get<double>());
    else if (step == 0)
      break;  // before the first step: nothing older to average
  }
  if (snapshot && !rates.empty()) snapshot->rays_per_s = Mean(rates);
  return snapshot;
}

MatrixProgress::MatrixProgress(std::vector<JobInfo> jobs, int slots) : slots_(std::max(1, slots)) {
  for (JobInfo& info : jobs) {
    Track t;
    t.info = std::move(info);
    tracks_.push_back(std::move(t));
  }
}

void MatrixProgress::Start(size_t k, double now_s) {
  Track& t = tracks_.at(k);
  t = Track{t.info};
  t.state = State::kRunning;
  t.start_s = now_s;
  // A telemetry file last written before the child started belongs to an earlier run; the
  // second of slack covers file systems with coarse timestamps.
  t.file_start = fs::file_time_type::clock::now() - std::chrono::seconds(1);
}

void MatrixProgress::Finish(size_t k, double now_s, bool ok) {
  Track& t = tracks_.at(k);
  t.state = ok ? State::kDone : State::kFailed;
  t.end_s = now_s;
  ++finished_;
}

void MatrixProgress::Poll(double now_s) {
  for (size_t k = 0; k < tracks_.size(); ++k) {
    const Track& t = tracks_[k];
    if (t.state != State::kRunning || t.info.run_dir.empty()) continue;
    const auto snapshot =
        ReadTelemetryTail((fs::path(t.info.run_dir) / "telemetry.jsonl").string(), t.file_start);
    if (snapshot) Observe(k, now_s, *snapshot);
  }
}

void MatrixProgress::Observe(size_t k, double now_s, const TelemetrySnapshot& snapshot) {
  Track& t = tracks_.at(k);
  if (!t.seen || snapshot.step < t.step) {  // first reading, or the file was rewritten (resume)
    t.seen = true;
    t.first_s = t.last_change_s = now_s;
    t.first_step = snapshot.step;
  } else if (snapshot.step > t.step) {
    t.last_change_s = now_s;
  }
  t.step = snapshot.step;
  t.train_seconds = snapshot.train_seconds;
  if (snapshot.rays_per_s > 0) t.rays_per_s = snapshot.rays_per_s;
  if (t.info.total_steps > 0 && t.step >= t.info.total_steps && t.reached_end_s < 0)
    t.reached_end_s = now_s;
}

double MatrixProgress::SecondsPerStep(const Track& t) const {
  if (!t.seen) return kUnknown;
  // The wall clock, as the runner saw the steps advance (includes probes and checkpoints).
  if (t.step > t.first_step && t.last_change_s > t.first_s)
    return (t.last_change_s - t.first_s) / static_cast<double>(t.step - t.first_step);
  if (t.step > 0 && t.train_seconds > 0) return t.train_seconds / static_cast<double>(t.step);
  return kUnknown;
}

double MatrixProgress::MethodSecondsPerStep(const std::string& method) const {
  std::vector<double> same, all;
  for (const Track& t : tracks_) {
    if (t.state == State::kPending || t.state == State::kFailed) continue;
    const double s = SecondsPerStep(t);
    if (!std::isfinite(s)) continue;
    all.push_back(s);
    if (t.info.method == method) same.push_back(s);
  }
  return same.empty() ? Mean(all) : Mean(same);
}

double MatrixProgress::MeanSetup() const {
  std::vector<double> v;
  for (const Track& t : tracks_)
    if (t.state == State::kDone && t.seen) v.push_back(std::max(0.0, t.first_s - t.start_s));
  return v.empty() ? 0.0 : Mean(v);
}

double MatrixProgress::MeanFinishing() const {
  std::vector<double> v;
  for (const Track& t : tracks_)
    if (t.state == State::kDone && t.reached_end_s >= 0)
      v.push_back(std::max(0.0, t.end_s - t.reached_end_s));
  return v.empty() ? 0.0 : Mean(v);
}

double MatrixProgress::Estimate(const Track& t) const {
  return MeanSetup() + static_cast<double>(t.info.total_steps) * MethodSecondsPerStep(t.info.method) +
         MeanFinishing();
}

double MatrixProgress::Remaining(const Track& t, double now_s) const {
  switch (t.state) {
    case State::kDone:
    case State::kFailed:
      return 0;
    case State::kPending:
      return Estimate(t);
    case State::kRunning:
      break;
  }
  if (!t.seen) {  // setting up: the whole training is still ahead
    return std::max(0.0, MeanSetup() - (now_s - t.start_s)) +
           static_cast<double>(t.info.total_steps) * MethodSecondsPerStep(t.info.method) +
           MeanFinishing();
  }
  if (t.step >= t.info.total_steps) return std::max(0.0, MeanFinishing() - (now_s - t.reached_end_s));
  double per_step = SecondsPerStep(t);
  if (!std::isfinite(per_step)) per_step = MethodSecondsPerStep(t.info.method);
  if (!std::isfinite(per_step)) return kUnknown;  // (std::max below would hide a NaN)
  // Telemetry comes every log_every steps: count down between lines.
  const double training =
      std::max(0.0, static_cast<double>(t.info.total_steps - t.step) * per_step -
                        (now_s - t.last_change_s));
  return training + MeanFinishing();
}

double MatrixProgress::JobRemaining(size_t k, double now_s) const {
  return Remaining(tracks_.at(k), now_s);
}

double MatrixProgress::MatrixRemaining(double now_s) const {
  // The runner starts the pending jobs in order, each on the first slot that frees up.
  std::vector<double> slots;
  for (const Track& t : tracks_)
    if (t.state == State::kRunning) slots.push_back(Remaining(t, now_s));
  while (static_cast<int>(slots.size()) < slots_) slots.push_back(0);
  for (const Track& t : tracks_) {
    if (t.state != State::kPending) continue;
    auto first_free = std::min_element(slots.begin(), slots.end());
    *first_free += Estimate(t);
  }
  double end = 0;
  for (double s : slots) {
    if (!std::isfinite(s)) return kUnknown;
    end = std::max(end, s);
  }
  return end;
}

std::string MatrixProgress::JobPart(size_t k, double now_s) const {
  const Track& t = tracks_[k];
  std::string part = fmt::format("[{}/{}] {} {}/{} seed {}: ", k + 1, tracks_.size(), t.info.method,
                                 t.info.dataset, t.info.scene, t.info.seed);
  if (!t.seen) return part + "starting (" + FormatDuration(now_s - t.start_s) + ")";
  if (t.step >= t.info.total_steps)
    return part + "rendering and evaluating (" + FormatDuration(now_s - t.reached_end_s) + ")";
  const double percent =
      t.info.total_steps > 0 ? 100.0 * static_cast<double>(t.step) / t.info.total_steps : 0.0;
  return part + fmt::format("step {}/{} ({:.0f}%) {} ETA {}", t.step, t.info.total_steps, percent,
                            Rays(t.rays_per_s), FormatDuration(Remaining(t, now_s)));
}

std::string MatrixProgress::Line(double now_s) const {
  std::string line;
  for (size_t k = 0; k < tracks_.size(); ++k) {
    if (tracks_[k].state != State::kRunning) continue;
    if (!line.empty()) line += "; ";
    line += JobPart(k, now_s);
  }
  if (!line.empty()) line += " | ";
  return line + fmt::format("matrix {}/{} finished, ETA {}", finished_, tracks_.size(),
                            FormatDuration(MatrixRemaining(now_s)));
}

StatusLine::StatusLine(FILE* out, double plain_interval_s)
    : out_(out), tty_(out != nullptr && ::isatty(::fileno(out))), interval_s_(plain_interval_s),
      last_s_(Now()) {}

double StatusLine::Now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void StatusLine::Show(const std::string& line, bool force) {
  if (out_ == nullptr) return;
  const double now = Now();
  if (tty_) {
    if (drawn_ && !force && now - last_s_ < 0.5) return;
    std::string shown = line;
    winsize size{};
    // A line longer than the terminal would wrap, and "\r" would then redraw only its tail.
    if (::ioctl(::fileno(out_), TIOCGWINSZ, &size) == 0 && size.ws_col > 1 &&
        shown.size() >= size.ws_col) {
      shown.resize(size.ws_col - 1);
    }
    std::fprintf(out_, "\r\033[K%s", shown.c_str());
    drawn_ = true;
  } else {
    if (!force && now - last_s_ < interval_s_) return;
    std::fprintf(out_, "%s\n", line.c_str());
  }
  last_s_ = now;
  std::fflush(out_);
}

void StatusLine::Clear() {
  if (out_ == nullptr) return;
  if (tty_) {
    if (drawn_) std::fprintf(out_, "\r\033[K");
    drawn_ = false;
    std::fflush(out_);
  } else {
    last_s_ = Now();
  }
}

}  // namespace wsnerf
