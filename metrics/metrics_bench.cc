// Metric timings on a 600x400 RGB pair (SSIM in each convention, PSNR, NIQE) and LPIPS with
// random weights on 256x256. The pair is also written to $TMPDIR/wsnerf_metrics_bench_{pred,gt}.png
// so that bench/ssim_skimage.py can time scikit-image on the very same images.

#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>

#include <filesystem>

#include "core/bench_reporter.h"
#include "core/image_io.h"
#include "core/testing.h"
#include "metrics/lpips.h"
#include "metrics/niqe.h"
#include "metrics/psnr.h"
#include "metrics/ssim.h"

namespace wsnerf {
namespace {

constexpr int kWidth = 600, kHeight = 400;

struct BenchPair {
  at::Tensor pred, gt;
};

const BenchPair& Pair() {
  static const BenchPair pair = [] {
    at::manual_seed(11);
    const at::Tensor y = at::arange(kHeight, at::kFloat).view({kHeight, 1, 1});
    const at::Tensor x = at::arange(kWidth, at::kFloat).view({1, kWidth, 1});
    const at::Tensor c = at::arange(3, at::kFloat).view({1, 1, 3});
    at::Tensor gt = 0.5 + 0.25 * at::sin(x / 11.0 + c) * at::cos(y / 17.0 - c) +
                    0.1 * at::rand({kHeight, kWidth, 3});
    gt = QuantizeTo8Bit(gt.clamp(0, 1));
    const at::Tensor pred = QuantizeTo8Bit((gt + 0.05 * at::randn(gt.sizes())).clamp(0, 1));
    const std::filesystem::path tmp = std::filesystem::temp_directory_path();
    WriteImage((tmp / "wsnerf_metrics_bench_pred.png").string(), {pred, ColorSpace::kSrgb});
    WriteImage((tmp / "wsnerf_metrics_bench_gt.png").string(), {gt, ColorSpace::kSrgb});
    return BenchPair{pred, gt};
  }();
  return pair;
}

void SetPixelRate(benchmark::State& state, double pixels) {
  state.counters["Mpix_per_s"] =
      benchmark::Counter(pixels * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}

// Second argument: OpenCV threads (0 = its default pool, 1 = everything on the calling thread,
// the fair comparison with single-threaded scikit-image).
class ScopedCvThreads {
 public:
  explicit ScopedCvThreads(int threads) : saved_(cv::getNumThreads()) {
    if (threads > 0) cv::setNumThreads(threads);
  }
  ~ScopedCvThreads() { cv::setNumThreads(saved_); }

 private:
  int saved_;
};

void BM_Ssim(benchmark::State& state) {
  const auto convention = static_cast<SsimConvention>(state.range(0));
  const ScopedCvThreads threads(static_cast<int>(state.range(1)));
  const BenchPair& p = Pair();
  state.SetLabel(SsimConventionName(convention) +
                 (state.range(1) == 1 ? " 1 thread" : " default threads"));
  for (auto _ : state) benchmark::DoNotOptimize(Ssim(p.pred, p.gt, convention));
  SetPixelRate(state, kWidth * kHeight);
}
BENCHMARK(BM_Ssim)
    ->ArgsProduct({{static_cast<int>(SsimConvention::kDeblurNerf),
                    static_cast<int>(SsimConvention::kGauss),
                    static_cast<int>(SsimConvention::kMatlab)},
                   {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Psnr(benchmark::State& state) {
  const BenchPair& p = Pair();
  for (auto _ : state) benchmark::DoNotOptimize(Psnr(p.pred, p.gt));
  SetPixelRate(state, kWidth * kHeight);
}
BENCHMARK(BM_Psnr)->Unit(benchmark::kMillisecond);

void BM_Niqe(benchmark::State& state) {
  static const NiqeModel model = ReadNiqeModel(testing::SharedData("niqe/modelparameters.mat"));
  const ScopedCvThreads threads(static_cast<int>(state.range(0)));
  const BenchPair& p = Pair();
  for (auto _ : state) benchmark::DoNotOptimize(Niqe(p.pred, model));
  SetPixelRate(state, kWidth * kHeight);
}
BENCHMARK(BM_Niqe)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LpipsRandomWeights(benchmark::State& state) {
  const auto net = static_cast<LpipsNet>(state.range(0));
  at::manual_seed(12);
  std::map<std::string, at::Tensor> t;
  for (const auto& [name, shape] : LpipsExpectedTensors(net)) t[name] = at::randn(shape) * 0.05;
  const Lpips lpips = Lpips::FromTensors(t, net, "random");
  const at::Tensor a = at::rand({256, 256, 3}), b = at::rand({256, 256, 3});
  state.SetLabel(LpipsNetName(net) + " random-init 256x256");
  benchmark::DoNotOptimize(lpips.Distance(a, b));  // warm-up: oneDNN primitive creation
  for (auto _ : state) benchmark::DoNotOptimize(lpips.Distance(a, b));
  SetPixelRate(state, 256 * 256);
}
BENCHMARK(BM_LpipsRandomWeights)
    ->Arg(static_cast<int>(LpipsNet::kAlex))
    ->Arg(static_cast<int>(LpipsNet::kVgg))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace wsnerf

WSNERF_BENCHMARK_MAIN();
