// ISO 2631-1 weighting and reduction of 9 channels at 25.6 kHz (three triaxial
// accelerometers as on the scooter of DESIGN.md: x, y Wd, z Wk each), on one core.
// Counter real_time_factor = seconds of signal processed per second of wall time.
// Run: build-h/tests/bench/bin/bench_metrics (or build-h/bin/bench_metrics)
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "twin/metrics/comfort.hpp"
#include "twin/metrics/preprocess.hpp"
#include "twin/metrics/weighting.hpp"

namespace twm = twin::metrics;

namespace {

constexpr double fs = 25600.0;
constexpr std::size_t channels = 9;

std::vector<twm::Weighting> seat_weightings() {
  using W = twm::Weighting;
  return {W::Wd, W::Wd, W::Wk, W::Wd, W::Wd, W::Wk, W::Wd, W::Wd, W::Wk};
}

std::vector<double> signal(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(n);
  for (auto& v : x) v = g(rng);
  return x;
}

void set_rtf(benchmark::State& state, std::size_t frames_per_iteration) {
  state.counters["real_time_factor"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * frames_per_iteration / fs,
      benchmark::Counter::kIsRate);
  state.counters["ns_per_channel_sample"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * frames_per_iteration * channels,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// The product path: lock-step bank filter + lock-step accumulator, 0.1 s chunks.
void BM_WeightAndReduce_Bank(benchmark::State& state) {
  const std::size_t frames = static_cast<std::size_t>(state.range(0));
  twm::WeightingFilterBank bank(seat_weightings(), fs);
  twm::ComfortAccumulatorBank acc(channels, fs);
  const auto x = signal(frames * channels, 1);
  std::vector<double> y(x.size());
  for (auto _ : state) {
    bank.process(x.data(), y.data(), frames);
    acc.add(y.data(), frames);
    benchmark::DoNotOptimize(y.data());
  }
  benchmark::DoNotOptimize(acc.metrics(0).aw);
  set_rtf(state, frames);
}
BENCHMARK(BM_WeightAndReduce_Bank)->Arg(2560)->Arg(256)->UseRealTime();

// Per channel: nine WeightingFilter + ComfortAccumulator pairs on planar data.
void BM_WeightAndReduce_PerChannel(benchmark::State& state) {
  const std::size_t frames = static_cast<std::size_t>(state.range(0));
  std::vector<twm::WeightingFilter> filters;
  std::vector<twm::ComfortAccumulator> accs;
  for (auto w : seat_weightings()) filters.emplace_back(w, fs), accs.emplace_back(fs);
  const auto x = signal(frames * channels, 1);
  std::vector<double> y(frames);
  for (auto _ : state) {
    for (std::size_t c = 0; c < channels; ++c) {
      filters[c].process(x.data() + c * frames, y.data(), frames);
      accs[c].add(y.data(), frames);
    }
    benchmark::DoNotOptimize(y.data());
  }
  set_rtf(state, frames);
}
BENCHMARK(BM_WeightAndReduce_PerChannel)->Arg(2560)->UseRealTime();

// Decimation-friendly path: every weighting is band-limited to 100 Hz, so each channel is
// decimated by 16 (two Kaiser stages, alias-free to 250 Hz, 60 dB) and weighted and
// reduced at 1.6 kHz (above every weighting's minimum rate, docs/comfort.md).
void BM_Decimate16_WeightAndReduce(benchmark::State& state) {
  const std::size_t frames = 2560, M = 16;
  std::vector<twm::Decimator> dec;
  for (std::size_t c = 0; c < channels; ++c) dec.emplace_back(fs, M, 250.0);
  twm::WeightingFilterBank bank(seat_weightings(), fs / M);
  twm::ComfortAccumulatorBank acc(channels, fs / M);
  const auto x = signal(frames * channels, 1);
  std::vector<double> lo(frames / M + 1), inter(channels * (frames / M + 1));
  for (auto _ : state) {
    std::size_t k = 0;
    for (std::size_t c = 0; c < channels; ++c) {
      k = dec[c].process(x.data() + c * frames, frames, lo.data());
      for (std::size_t i = 0; i < k; ++i) inter[i * channels + c] = lo[i];
    }
    bank.process(inter.data(), inter.data(), k);
    acc.add(inter.data(), k);
    benchmark::DoNotOptimize(inter.data());
  }
  benchmark::DoNotOptimize(acc.metrics(0).aw);
  set_rtf(state, frames);
}
BENCHMARK(BM_Decimate16_WeightAndReduce)->UseRealTime();

void BM_DecimateOnly(benchmark::State& state) {
  const std::size_t frames = 2560, M = 16;
  std::vector<twm::Decimator> dec;
  for (std::size_t c = 0; c < channels; ++c) dec.emplace_back(fs, M, 250.0);
  const auto x = signal(frames * channels, 1);
  std::vector<double> lo(frames / M + 1);
  for (auto _ : state) {
    for (std::size_t c = 0; c < channels; ++c)
      benchmark::DoNotOptimize(dec[c].process(x.data() + c * frames, frames, lo.data()));
  }
  state.counters["taps"] = static_cast<double>(dec[0].stages()[0].taps.size() * 100 +
                                               dec[0].stages()[1].taps.size());
  set_rtf(state, frames);
}
BENCHMARK(BM_DecimateOnly)->UseRealTime();

void BM_WeightOnly_Bank(benchmark::State& state) {
  const std::size_t frames = 2560;
  twm::WeightingFilterBank bank(seat_weightings(), fs);
  const auto x = signal(frames * channels, 1);
  std::vector<double> y(x.size());
  for (auto _ : state) {
    bank.process(x.data(), y.data(), frames);
    benchmark::DoNotOptimize(y.data());
  }
  set_rtf(state, frames);
}
BENCHMARK(BM_WeightOnly_Bank)->UseRealTime();

void BM_ReduceOnly_Bank(benchmark::State& state) {
  const std::size_t frames = 2560;
  twm::ComfortAccumulatorBank acc(channels, fs);
  const auto x = signal(frames * channels, 1);
  for (auto _ : state) {
    acc.add(x.data(), frames);
    benchmark::ClobberMemory();
  }
  set_rtf(state, frames);
}
BENCHMARK(BM_ReduceOnly_Bank)->UseRealTime();

// Pre-processing: Kaiser low-pass at 25.6 kHz, 9 channels one after the other.
// Arg 0: pass-band edge (Hz); arg 1: decimation factor (1 = full-rate output).
void BM_FirLowpass(benchmark::State& state) {
  const double f_pass = static_cast<double>(state.range(0));
  const std::size_t decim = static_cast<std::size_t>(state.range(1));
  const double f_stop = f_pass * 1.6;  // transition 250 -> 400 Hz, 50 -> 80 Hz
  const auto design = twm::design_lowpass_kaiser(fs, f_pass, f_stop, 60.0);
  std::vector<twm::FirFilter> firs;
  for (std::size_t c = 0; c < channels; ++c) firs.emplace_back(design, decim);
  const std::size_t frames = 2560;
  const auto x = signal(frames * channels, 2);
  std::vector<double> y(frames);
  for (auto _ : state) {
    for (std::size_t c = 0; c < channels; ++c) {
      const std::size_t n = firs[c].process(x.data() + c * frames, frames, y.data());
      benchmark::DoNotOptimize(n);
    }
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["taps"] = static_cast<double>(design.taps.size());
  set_rtf(state, frames);
}
BENCHMARK(BM_FirLowpass)
    ->Args({250, 1})
    ->Args({250, 16})
    ->Args({50, 1})
    ->Args({50, 64})
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
