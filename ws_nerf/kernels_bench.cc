// Kernel benchmarks (SPEC 10): fused vs plain-libtorch reference for the hash encoding and the
// compositing (forward + backward), the field query, and a full render step. Each benchmark
// prints one JSON line; the speedups are printed after both sides ran.

#include "core/environment.h"
#include "ws_nerf/compositing.h"
#include "ws_nerf/field.h"
#include "ws_nerf/hash_encoding.h"
#include "ws_nerf/renderer.h"

#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <torch/csrc/autograd/autograd.h>

#include <cstdio>
#include <map>
#include <string>

namespace wsnerf {
namespace {

constexpr int64_t kRays = 4096;
constexpr int64_t kSamplesPerRay = 64;
constexpr int64_t kSamples = kRays * kSamplesPerRay;

std::map<std::string, double>& Rates() {
  static std::map<std::string, double> rates;
  return rates;
}

void Report(benchmark::State& state, int64_t samples_per_iter) {
  state.counters["samples_per_s"] =
      benchmark::Counter(double(samples_per_iter), benchmark::Counter::kIsIterationInvariantRate);
}

// Sample positions as a renderer produces them: kRays rays through the unit cube, kSamplesPerRay
// ordered samples each (consecutive samples are close, as in training; uniform random points
// would be the cache worst case).
at::Tensor RaySamplePositions() {
  at::Tensor o = at::rand({kRays, 1, 3}) * 0.5 + 0.25;
  at::Tensor d = at::randn({kRays, 1, 3});
  d = d / d.norm(2, 2, true);
  at::Tensor t = at::linspace(-0.5, 0.5, kSamplesPerRay).view({1, kSamplesPerRay, 1});
  return (o + t * d).clamp(0, 1).reshape({-1, 3}).contiguous();
}

HashEncodingOptions BenchEncoding() {
  HashEncodingOptions o;  // tcnn defaults except a CPU-sized table (2^17 per level)
  o.log2_table_size = 17;
  return o;
}

template <bool kFused>
void BM_HashEncodingFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  const HashGridLayout layout = MakeHashGridLayout(BenchEncoding());
  at::Tensor table = InitHashTable(layout, 1e-4).requires_grad_(true);
  at::Tensor x = RaySamplePositions().requires_grad_(true);
  at::Tensor g = at::randn({kSamples, layout.num_levels * layout.features_per_level});
  for (auto _ : state) {
    at::Tensor y = kFused ? HashEncode(x, table, layout) : HashEncodeReference(x, table, layout);
    auto grads = torch::autograd::grad({y}, {x, table}, {g});
    benchmark::DoNotOptimize(grads[1].data_ptr());
  }
  Report(state, kSamples);
}

template <bool kFused>
void BM_CompositingFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  at::Tensor sigma = (at::rand({kSamples}) * 2).requires_grad_(true);
  at::Tensor rgb = at::rand({kSamples, 3}).requires_grad_(true);
  at::Tensor t = at::rand({kSamples}).requires_grad_(true);
  at::Tensor dt = at::full({kSamples}, 0.02f).requires_grad_(true);
  at::Tensor ray_indices = at::arange(kRays, at::kLong).repeat_interleave(kSamplesPerRay);
  at::Tensor ray_offsets = at::arange(kRays + 1, at::kLong) * kSamplesPerRay;
  at::Tensor g_rgb = at::randn({kRays, 3}), g_d = at::randn({kRays}), g_a = at::randn({kRays});
  for (auto _ : state) {
    CompositeOutput o = kFused ? Composite(sigma, rgb, t, dt, ray_offsets)
                               : CompositeReference(sigma, rgb, t, dt, ray_indices, ray_offsets);
    at::Tensor loss = (o.rgb * g_rgb).sum() + (o.depth * g_d).sum() + (o.accumulation * g_a).sum();
    auto grads = torch::autograd::grad({loss}, {sigma, rgb, t, dt});
    benchmark::DoNotOptimize(grads[0].data_ptr());
  }
  Report(state, kSamples);
}

FieldOptions BenchField() {
  FieldOptions o;
  o.encoding = BenchEncoding();
  o.contraction.type = "aabb";
  return o;
}

void BM_FieldQueryFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  RadianceField field(BenchField());
  const int64_t n = state.range(0);
  at::Tensor x = (RaySamplePositions().slice(0, 0, n) * 2 - 1).requires_grad_(true);
  at::Tensor d = at::randn({n, 3});
  for (auto _ : state) {
    FieldOutput out = field.Query(x, d);
    at::Tensor loss = out.sigma.sum() + out.rgb.sum();
    std::vector<at::Tensor> inputs = field.parameters();
    inputs.push_back(x);
    auto grads = torch::autograd::grad({loss}, inputs);
    benchmark::DoNotOptimize(grads[0].data_ptr());
  }
  Report(state, n);
}

// A render step as the trainer runs it: rays (here 4096 x 7 virtual cameras = 28672) through
// the field without occupancy skipping, loss on rgb, backward to parameters and ray origins.
void BM_RenderFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  RadianceField field(BenchField());
  const int64_t n = state.range(0);
  const int samples = int(state.range(1));
  at::Tensor o = (at::rand({n, 3}) * 0.2 - 0.1);
  o.select(1, 2).fill_(-1.0);
  o.requires_grad_(true);
  at::Tensor d = at::rand({n, 3}) * 0.6 - 0.3;
  d.select(1, 2).fill_(1.0);
  d.requires_grad_(true);
  RenderOptions ro;
  ro.near = 0.05;
  ro.far = 2.0;
  ro.max_samples_per_ray = samples;
  ro.stratified = true;
  at::Tensor target = at::rand({n, 3});
  int64_t total_samples = 0;
  for (auto _ : state) {
    RenderOutput out = Render(field, Rays{o, d}, ro);
    at::Tensor loss = (out.rgb - target).pow(2).mean();
    std::vector<at::Tensor> inputs = field.parameters();
    inputs.push_back(o);
    inputs.push_back(d);
    auto grads = torch::autograd::grad({loss}, inputs);
    benchmark::DoNotOptimize(grads[0].data_ptr());
    total_samples += out.num_samples;
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(double(total_samples), benchmark::Counter::kIsRate);
  state.counters["rays_per_s"] =
      benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_HashEncodingFwdBwd<true>)->Name("hash_encoding_fused")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()
    ->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_HashEncodingFwdBwd<false>)->Name("hash_encoding_reference")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()
    ->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_CompositingFwdBwd<true>)->Name("compositing_fused")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()
    ->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_CompositingFwdBwd<false>)->Name("compositing_reference")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()
    ->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_FieldQueryFwdBwd)->Name("field_query")->Arg(kSamples)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_RenderFwdBwd)->Name("render")->Args({4096 * 7, 32})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

// Collects the per-benchmark real time per iteration and prints the JSON lines.
class JsonReporter : public benchmark::ConsoleReporter {
 public:
  JsonReporter() : ConsoleReporter(OO_Tabular) {}  // no colour codes around the JSON lines
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      // Repeated benchmarks (the fused/reference pairs) report the median of 3 repetitions:
      // other load on the machine makes single runs noisy.
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name != "median") continue;
      const std::string name = run.run_name.function_name;
      const double seconds = run.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
      const double cpu_seconds = run.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
      double samples_per_s = 0;
      auto it = run.counters.find("samples_per_s");
      if (it != run.counters.end()) samples_per_s = it->second.value;
      Rates()[name] = samples_per_s;
      std::string extra = run.run_type == Run::RT_Aggregate ? ",\"statistic\":\"median of 3\"" : "";
      auto rit = run.counters.find("rays_per_s");
      if (rit != run.counters.end()) extra = ",\"rays_per_s\":" + std::to_string(rit->second.value);
      // samples per CPU-second (all threads): robust to other load on the machine.
      if (cpu_seconds > 0 && seconds > 0) {
        extra += ",\"samples_per_cpu_s\":" + std::to_string(samples_per_s * seconds / cpu_seconds);
      }
      char line[512];
      std::snprintf(line, sizeof(line),
                    "{\"bench\":\"%s\",\"seconds_per_iter\":%.6f,\"cpu_seconds_per_iter\":%.6f,"
                    "\"samples_per_s\":%.1f,\"threads\":%d%s}",
                    name.c_str(), seconds, cpu_seconds, samples_per_s, at::get_num_threads(),
                    extra.c_str());
      GetOutputStream() << line << std::endl;
    }
  }
};

void PrintSpeedup(const std::string& what, double bar) {
  auto& r = Rates();
  const std::string fused = what + "_fused", ref = what + "_reference";
  if (!r.count(fused) || !r.count(ref) || r[ref] <= 0) return;
  const double speedup = r[fused] / r[ref];
  std::printf("{\"bench\":\"%s_speedup\",\"fused_samples_per_s\":%.1f,\"reference_samples_per_s\":%.1f,"
              "\"speedup\":%.2f,\"bar\":%.1f,\"meets_bar\":%s}\n",
              what.c_str(), r[fused], r[ref], speedup, bar, speedup >= bar ? "true" : "false");
}

}  // namespace
}  // namespace wsnerf

int main(int argc, char** argv) {
  // The process settings of `wsnerf` itself (quiet thread pools, all cores, no mmap churn), so
  // that both sides of each comparison run as they would in training.
  wsnerf::ReexecWithQuietThreadPools(argv);
  wsnerf::ConfigureProcess();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  wsnerf::JsonReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  wsnerf::PrintSpeedup("hash_encoding", 20.0);
  wsnerf::PrintSpeedup("compositing", 5.0);
  benchmark::Shutdown();
  return 0;
}
