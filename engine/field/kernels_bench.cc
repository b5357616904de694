// Kernel benchmarks (SPEC 10): fused vs plain-libtorch reference for the hash encoding and the
// compositing (forward + backward); the MLPs, the field query and a full render step in float32
// and in bf16 (mixed_precision.h); the GEMM rates behind them; the machine's limits the README
// compares them with (a large square GEMM, random row reads and adds). Every benchmark warms up before it
// is timed (a first iteration page-faults every new buffer in) and reports the median of several
// repetitions. Each prints one JSON line; the ratios are printed after both sides ran.

#include "core/bench_reporter.h"
#include "engine/field/compositing.h"
#include "engine/field/field.h"
#include "engine/field/hash_encoding.h"
#include "engine/field/mixed_precision.h"
#include "engine/field/renderer.h"

#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <torch/csrc/autograd/autograd.h>

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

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

// The quick training preset's encoding (engine/trainer/train_presets.cc): 12 levels of 2^16.
HashEncodingOptions QuickEncoding() {
  HashEncodingOptions o;
  o.num_levels = 12;
  o.log2_table_size = 16;
  o.max_resolution = 1024;
  return o;
}

// range(0): 0 = BenchEncoding, 1 = QuickEncoding.
template <bool kFused>
void BM_HashEncodingFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  const HashGridLayout layout =
      MakeHashGridLayout(state.range(0) == 1 ? QuickEncoding() : BenchEncoding());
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

// The machine's limit for the hash encoding's memory pattern: rows of 8 bytes (F = 2 floats) at
// random in a table of range(0) rows (2^17: one level of the bench's encoding, 1 MB; 2^21: 16 MB,
// all its levels), indices precomputed and streamed, each row prefetched 64 accesses ahead as the
// kernels do. range(1): 0 = read (the forward's gather and the position gradient), 1 = add into
// the row (the backward's scatter). Reports row accesses per second over both threads.
void BM_RandomRowAccess(benchmark::State& state) {
  const int64_t rows = state.range(0);
  const bool write = state.range(1) == 1;
  constexpr int64_t kAccesses = int64_t(1) << 22;
  constexpr int64_t kAhead = 64;
  std::vector<float> table(2 * rows, 1.0f);
  std::vector<uint32_t> index(kAccesses);
  uint64_t x = 88172645463325252ull;  // xorshift64: cheap, reproducible
  for (uint32_t& i : index) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    i = uint32_t(x % uint64_t(rows));
  }
  float* t = table.data();
  const uint32_t* idx = index.data();
  std::vector<float> sums(64, 0.0f);
  for (auto _ : state) {
    at::parallel_for(0, kAccesses, 1 << 16, [&](int64_t begin, int64_t end) {
      // Eight sums, so that the reads are not serialised by one chain of float additions.
      float sum[8] = {};
      for (int64_t i = begin; i < end; ++i) {
        if (i + kAhead < end) __builtin_prefetch(t + 2 * idx[i + kAhead], write ? 1 : 0, 1);
        float* row = t + 2 * idx[i];
        if (write) {
          row[0] += 1e-7f;
          row[1] += 1e-7f;
        } else {
          sum[i & 7] += row[0];
          sum[(i + 4) & 7] += row[1];
        }
      }
      for (float v : sum) sums[at::get_thread_num() % 64] += v;
    });
    benchmark::DoNotOptimize(sums.data());
    benchmark::ClobberMemory();
  }
  state.counters["rows_per_s"] =
      benchmark::Counter(double(kAccesses), benchmark::Counter::kIsIterationInvariantRate);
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

FieldOptions BenchField(Precision precision) {
  FieldOptions o;
  o.encoding = BenchEncoding();
  o.contraction.type = ContractionType::kAabb;
  o.precision = PrecisionName(precision);
  return o;
}

Precision PrecisionArg(const benchmark::State& state) {
  return state.range(0) == 16 ? Precision::kBFloat16 : Precision::kFloat32;
}

// The GEMM behind the MLPs: [32768,64] x [64,64] (a hidden layer on a 32k-sample chunk);
// range(1) = 1: a square 1024^3 product instead, the best rate the library reaches here (the
// machine's limit that the README's table compares the MLPs with).
void BM_Gemm(benchmark::State& state) {
  at::manual_seed(0);
  const at::ScalarType type = PrecisionArg(state) == Precision::kBFloat16 ? at::kBFloat16 : at::kFloat;
  const bool square = state.range(1) == 1;
  const int64_t m = square ? 1024 : 32768, k = square ? 1024 : 64, n = square ? 1024 : 64;
  at::Tensor a = at::randn({m, k}).to(type), b = at::randn({k, n}).to(type);
  at::Tensor c = at::empty({m, n}, type);
  for (auto _ : state) {
    at::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr());
  }
  state.counters["gflop_per_s"] =
      benchmark::Counter(2.0 * m * k * n * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

// The density and colour MLPs of the field alone (its shapes and LinearIn), forward + backward
// to the weights and the encoding's output, on kSamples samples.
void BM_MlpFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  const Precision precision = PrecisionArg(state);
  const FieldOptions o = BenchField(precision);
  const int64_t in = o.encoding.OutputDim(), sh = o.sh_degree * o.sh_degree;
  torch::nn::Linear d0(in, o.density_hidden_width), d1(o.density_hidden_width, 1 + o.geo_features);
  torch::nn::Linear c0(o.geo_features + sh, o.color_hidden_width),
      c1(o.color_hidden_width, o.color_hidden_width), c2(o.color_hidden_width, 3);
  at::Tensor x = at::randn({kSamples, in}).requires_grad_(true);
  at::Tensor dirs = at::randn({kSamples, sh}).to(precision == Precision::kBFloat16 ? at::kBFloat16 : at::kFloat);
  std::vector<at::Tensor> inputs = {x};
  for (auto* layer : {&d0, &d1, &c0, &c1, &c2}) {
    for (const auto& p : (*layer)->parameters()) inputs.push_back(p);
  }
  for (auto _ : state) {
    at::Tensor trunk = LinearIn(precision, at::relu(LinearIn(precision, x, d0)), d1);
    at::Tensor h = at::cat({trunk.slice(1, 1), dirs}, 1);
    h = at::relu(LinearIn(precision, at::relu(LinearIn(precision, h, c0)), c1));
    at::Tensor rgb = at::sigmoid(LinearIn(precision, h, c2).to(at::kFloat));
    at::Tensor loss = at::exp(trunk.select(1, 0).to(at::kFloat) - 1).sum() + rgb.sum();
    auto grads = torch::autograd::grad({loss}, inputs);
    benchmark::DoNotOptimize(grads[0].data_ptr());
  }
  Report(state, kSamples);
}

void BM_FieldQueryFwdBwd(benchmark::State& state) {
  at::manual_seed(0);
  RadianceField field(BenchField(PrecisionArg(state)));
  const int64_t n = state.range(1);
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
  RadianceField field(BenchField(PrecisionArg(state)));
  const int64_t n = state.range(1);
  const int samples = int(state.range(2));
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

// Precision arguments: 32 = float32 (the old path), 16 = bf16. Warm-up and repetitions come
// from kTimingDefaults (Google Benchmark's flags, which a user may override).
void Register(const char* name, void (*fn)(benchmark::State&), std::vector<int64_t> args) {
  benchmark::internal::Benchmark* b = benchmark::RegisterBenchmark(name, fn);
  if (!args.empty()) b->Args(args);
  b->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
}

void RegisterAll() {
  Register("gemm_fp32", BM_Gemm, {32, 0});
  Register("gemm_bf16", BM_Gemm, {16, 0});
  Register("gemm_square_fp32", BM_Gemm, {32, 1});
  Register("gemm_square_bf16", BM_Gemm, {16, 1});
  Register("hash_encoding_fused", BM_HashEncodingFwdBwd<true>, {0});
  Register("hash_encoding_reference", BM_HashEncodingFwdBwd<false>, {0});
  Register("hash_encoding_quick_fused", BM_HashEncodingFwdBwd<true>, {1});
  Register("random_rows_read_1mb", BM_RandomRowAccess, {int64_t(1) << 17, 0});
  Register("random_rows_add_1mb", BM_RandomRowAccess, {int64_t(1) << 17, 1});
  Register("random_rows_read_16mb", BM_RandomRowAccess, {int64_t(1) << 21, 0});
  Register("random_rows_add_16mb", BM_RandomRowAccess, {int64_t(1) << 21, 1});
  Register("compositing_fused", BM_CompositingFwdBwd<true>, {});
  Register("compositing_reference", BM_CompositingFwdBwd<false>, {});
  Register("mlp_fp32", BM_MlpFwdBwd, {32});
  Register("mlp_bf16", BM_MlpFwdBwd, {16});
  Register("field_query_fp32", BM_FieldQueryFwdBwd, {32, kSamples});
  Register("field_query_bf16", BM_FieldQueryFwdBwd, {16, kSamples});
  Register("render_fp32", BM_RenderFwdBwd, {32, 4096 * 7, 32});
  Register("render_bf16", BM_RenderFwdBwd, {16, 4096 * 7, 32});
}

// Warm code only (a cold first iteration of the field query ran at a fifth of its warm speed),
// and the median of 5 repetitions: other load on a shared machine makes single runs noisy.
const std::vector<std::string> kTimingDefaults = {
    "--benchmark_min_warmup_time=0.5", "--benchmark_min_time=0.5",
    "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true"};

// Our JSON line per benchmark (the median), and the rates kept for the ratios.
class KernelReporter : public JsonLineReporter {
 protected:
  std::string JsonLine(const Run& run) override {
    const bool single = run.run_type == Run::RT_Iteration && run.repetitions <= 1;
    if (!single && (run.run_type != Run::RT_Aggregate || run.aggregate_name != "median")) return "";
    const std::string name = run.run_name.function_name;
    const double unit = benchmark::GetTimeUnitMultiplier(run.time_unit);
    const double seconds = run.GetAdjustedRealTime() / unit;
    const double cpu_seconds = run.GetAdjustedCPUTime() / unit;
    std::string line = "{\"bench\":\"" + name + "\",\"seconds_per_iter\":" + Fixed(seconds, 6) +
                       ",\"cpu_seconds_per_iter\":" + Fixed(cpu_seconds, 6);
    for (const char* key : {"samples_per_s", "rays_per_s", "gflop_per_s", "rows_per_s"}) {
      auto it = run.counters.find(key);
      if (it == run.counters.end()) continue;
      Rates()[name] = it->second.value;
      line += std::string(",\"") + key + "\":" + Fixed(it->second.value, 1);
    }
    // samples per CPU-second (all threads): robust to other load on the machine.
    auto it = run.counters.find("samples_per_s");
    if (it != run.counters.end() && cpu_seconds > 0) {
      line += ",\"samples_per_cpu_s\":" + Fixed(it->second.value * seconds / cpu_seconds, 1);
    }
    line += ",\"threads\":" + std::to_string(at::get_num_threads()) +
            ",\"statistic\":\"" +
            (single ? std::string("one run") : "median of " + std::to_string(run.repetitions)) +
            "\"}";
    return line;
  }

 private:
  static std::string Fixed(double v, int digits) {
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
    return buffer;
  }
};

// {"bench":"<name>","<a>":..,"<b>":..,"ratio":a/b[,"bar":..,"meets_bar":..]} once both ran.
void PrintRatio(std::FILE* out, const std::string& name, const std::string& a,
                const std::string& b, double bar) {
  auto& r = Rates();
  if (!r.count(a) || !r.count(b) || r[b] <= 0) return;
  const double ratio = r[a] / r[b];
  std::fprintf(out, "{\"bench\":\"%s\",\"%s\":%.1f,\"%s\":%.1f,\"ratio\":%.2f", name.c_str(), a.c_str(),
              r[a], b.c_str(), r[b], ratio);
  if (bar > 0) std::fprintf(out, ",\"bar\":%.1f,\"meets_bar\":%s", bar, ratio >= bar ? "true" : "false");
  std::fprintf(out, "}\n");
}

}  // namespace
}  // namespace wsnerf

int main(int argc, char** argv) {
  wsnerf::RegisterAll();
  wsnerf::KernelReporter reporter;
  const int code = wsnerf::RunBenchmarks(argc, argv, reporter, wsnerf::kTimingDefaults);
  if (code != 0) return code;
  std::FILE* out = reporter.lines();
  std::fprintf(out, "{\"bench\":\"bf16\",\"precision_auto\":\"%s\",\"cpu_native_bf16\":%s,\"onednn\":%s}\n",
              wsnerf::PrecisionName(wsnerf::ResolvePrecision("auto")).c_str(),
              wsnerf::CpuHasNativeBf16() ? "true" : "false", wsnerf::HasOneDnn() ? "true" : "false");
  wsnerf::PrintRatio(out, "hash_encoding_speedup", "hash_encoding_fused", "hash_encoding_reference", 20.0);
  wsnerf::PrintRatio(out, "compositing_speedup", "compositing_fused", "compositing_reference", 5.0);
  wsnerf::PrintRatio(out, "gemm_bf16_speedup", "gemm_bf16", "gemm_fp32", 0);
  wsnerf::PrintRatio(out, "mlp_bf16_speedup", "mlp_bf16", "mlp_fp32", 0);
  // Issue 11's target: the field query at least 2x the float32 path where bf16 is available.
  wsnerf::PrintRatio(out, "field_query_bf16_speedup", "field_query_bf16", "field_query_fp32", 2.0);
  wsnerf::PrintRatio(out, "render_bf16_speedup", "render_bf16", "render_fp32", 0);
  return 0;
}
