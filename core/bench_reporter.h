#pragma once
// For *_bench.cc programs only (needs Google Benchmark): the console table plus one JSON line
// per benchmark with its time and counters, so that figures can be collected by scripts.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <vector>

#include "core/environment.h"

namespace wsnerf {

// Prints one JSON line per benchmark in addition to the console table.
class JsonLineReporter : public benchmark::ConsoleReporter {
 public:
  // No colour codes, so that the JSON lines start at the beginning of a line.
  JsonLineReporter() : benchmark::ConsoleReporter(OO_Tabular) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      std::printf("{\"bench\":\"%s\",\"ms_per_iter\":%.4f", run.benchmark_name().c_str(),
                  run.GetAdjustedRealTime());
      for (const auto& [name, counter] : run.counters) std::printf(",\"%s\":%.4f", name.c_str(), counter.value);
      std::printf("}\n");
    }
  }
};

}  // namespace wsnerf

// Use instead of BENCHMARK_MAIN().
#define WSNERF_BENCHMARK_MAIN()                          \
  int main(int argc, char** argv) {                      \
    ::wsnerf::ReexecWithQuietThreadPools(argv);          \
    ::wsnerf::ConfigureProcess();                        \
    benchmark::Initialize(&argc, argv);                  \
    ::wsnerf::JsonLineReporter reporter;                 \
    benchmark::RunSpecifiedBenchmarks(&reporter);        \
    benchmark::Shutdown();                               \
    return 0;                                            \
  }
