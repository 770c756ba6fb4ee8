// The product path of twin-monitor and `twinctl comfort`: nine ComfortChannel pipelines
// (services/monitor/channel_metrics.hpp; three triaxial seat accelerometers, x, y Wd and
// z Wk) fed 4096-sample chunks of a 25.6 kHz signal one channel at a time, as the
// service feeds SensorBatch values. Counter real_time_factor = seconds of signal (all
// nine channels) processed per second of wall time, on one core.
// Arg: 1 = decimate before weighting (the default, ComfortSetup::decimate), 0 = full rate.
// Run: build/bin/bench_monitor --benchmark_min_time=1 --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "services/monitor/channel_metrics.hpp"

namespace tmon = twin::monitor;

namespace {

constexpr double fs = 25600.0;
constexpr std::size_t channels = 9, chunk = 4096, chunks_per_channel = 6;

// Per channel: gravity on z, a few sines in the weighting band, Gaussian noise.
std::vector<double> signal(std::size_t c, std::size_t n) {
  std::mt19937_64 rng(100 + c);
  std::normal_distribution<double> g(0.0, 0.3);
  std::vector<double> x(n);
  const double offset = c % 3 == 2 ? 9.80665 : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    x[i] = offset + 0.5 * std::sin(2 * std::numbers::pi * 4.0 * t) + 0.2 * std::sin(2 * std::numbers::pi * 40.0 * t) +
           g(rng);
  }
  return x;
}

void BM_ChannelMetrics_9ch(benchmark::State& state) {
  const bool decimate = state.range(0) != 0;
  std::vector<tmon::ComfortChannel> pipes;
  const char* axes[3] = {"x", "y", "z"};
  for (std::size_t c = 0; c < channels; ++c) {
    tmon::ChannelMeta meta;
    meta.name = "p" + std::to_string(c / 3) + ".acc." + axes[c % 3];
    meta.quantity = "acceleration";
    meta.unit = "m/s^2";
    meta.body = "p" + std::to_string(c / 3);
    meta.location = "seat";
    meta.axis = axes[c % 3];
    meta.rate_hz = fs;
    auto setup = tmon::choose_comfort_setup(meta, {});
    setup.decimate = decimate;
    pipes.emplace_back(setup, fs);
  }
  std::vector<std::vector<double>> x;
  for (std::size_t c = 0; c < channels; ++c) x.push_back(signal(c, chunk * chunks_per_channel));
  std::size_t k = 0;
  for (auto _ : state) {
    for (std::size_t c = 0; c < channels; ++c) {
      pipes[c].add(std::span<const double>(x[c].data() + k * chunk, chunk));
    }
    k = (k + 1) % chunks_per_channel;
  }
  benchmark::DoNotOptimize(pipes[0].metrics().aw);
  const double frames = static_cast<double>(state.iterations()) * static_cast<double>(chunk);
  state.counters["real_time_factor"] = benchmark::Counter(frames / fs, benchmark::Counter::kIsRate);
  state.counters["ns_per_channel_sample"] =
      benchmark::Counter(frames * channels, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["decimation"] = static_cast<double>(pipes[0].decimation());
}
BENCHMARK(BM_ChannelMetrics_9ch)->Arg(0)->Arg(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
