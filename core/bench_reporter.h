#pragma once
// For *_bench.cc programs only (needs Google Benchmark): Google Benchmark's own display reporter
// (so --benchmark_format=console|json|csv and --benchmark_out keep working) plus one JSON line
// per benchmark run with its time and counters, so that figures can be collected by scripts.
// The JSON lines go to stdout after the console table, or to stderr when --benchmark_format
// makes stdout a JSON or CSV document (which must stay parseable).

#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>
#include <vector>

#include "core/environment.h"

namespace wsnerf {

class JsonLineReporter : public benchmark::BenchmarkReporter {
 public:
  // The display reporter is made on the first report, after benchmark::Initialize has parsed
  // --benchmark_format (the library reads the flag once, when it makes its default reporter).
  bool ReportContext(const Context& context) override {
    display_ = benchmark::CreateDefaultDisplayReporter();  // owned by the library
    lines_ = dynamic_cast<benchmark::ConsoleReporter*>(display_) != nullptr ? stdout : stderr;
    return display_->ReportContext(context);
  }
  void ReportRuns(const std::vector<Run>& runs) override {
    display_->ReportRuns(runs);
    std::fflush(stdout);
    for (const Run& run : runs) {
      const std::string line = JsonLine(run);
      if (!line.empty()) std::fprintf(lines_, "%s\n", line.c_str());
    }
    std::fflush(lines_);
  }
  void Finalize() override {
    if (display_ != nullptr) display_->Finalize();
  }
  // Where the JSON lines go (stdout, or stderr under --benchmark_format=json|csv): for lines a
  // program prints after the runs (ratios of two benchmarks).
  std::FILE* lines() const { return lines_; }

 protected:
  // One run's line ("" = none). Repeated benchmarks report each repetition and the aggregates;
  // by default only the median is printed.
  virtual std::string JsonLine(const Run& run) {
    if (run.run_type == Run::RT_Aggregate && run.aggregate_name != "median") return "";
    if (run.run_type == Run::RT_Iteration && run.repetitions > 1) return "";
    std::string line = "{\"bench\":\"" + run.benchmark_name() + "\"";
    line += ",\"ms_per_iter\":" + Number(run.GetAdjustedRealTime() * 1e3 /
                                         benchmark::GetTimeUnitMultiplier(run.time_unit));
    for (const auto& [name, counter] : run.counters) line += ",\"" + name + "\":" + Number(counter.value);
    return line + "}";
  }
  static std::string Number(double v) {
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%.4f", v);
    return buffer;
  }

 private:
  benchmark::BenchmarkReporter* display_ = nullptr;
  std::FILE* lines_ = stdout;
};

// The body of a benchmark program's main(): the process settings of `wsnerf` itself, Google
// Benchmark's flags (`defaults`, e.g. "--benchmark_repetitions=5", apply where the command line
// does not set the same flag), and `reporter` (a JsonLineReporter). Returns the exit code.
inline int RunBenchmarks(int argc, char** argv, JsonLineReporter& reporter,
                         const std::vector<std::string>& defaults = {}) {
  ::wsnerf::ReexecWithQuietThreadPools(argv);
  ::wsnerf::ConfigureProcess();
  std::vector<std::string> storage;
  for (const std::string& flag : defaults) {
    const std::string name = flag.substr(0, flag.find('='));
    bool given = false;
    for (int i = 1; i < argc; ++i) given = given || std::string(argv[i]).rfind(name + "=", 0) == 0;
    if (!given) storage.push_back(flag);
  }
  std::vector<char*> args(argv, argv + argc);
  for (std::string& flag : storage) args.push_back(flag.data());
  int count = static_cast<int>(args.size());
  args.push_back(nullptr);
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}

}  // namespace wsnerf

// Use instead of BENCHMARK_MAIN().
#define WSNERF_BENCHMARK_MAIN()                     \
  int main(int argc, char** argv) {                 \
    ::wsnerf::JsonLineReporter reporter;            \
    return ::wsnerf::RunBenchmarks(argc, argv, reporter); \
  }
