// Pre-processing: Kaiser FIR pass/stop bands and delay, zero-phase options, streaming
// chunking, decimation (alias rejection, delay, agreement of a_w with the full-rate path),
// mean removal, segment selection, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "twin/metrics/comfort.hpp"
#include "twin/metrics/preprocess.hpp"

namespace twin::metrics {
namespace {

constexpr double pi = std::numbers::pi;
double db(double x) { return 20 * std::log10(x); }

std::vector<double> sine(double f, double fs, std::size_t n, double phase = 0) {
  std::vector<double> x(n);
  for (std::size_t k = 0; k < n; ++k) x[k] = std::sin(2 * pi * f * k / fs + phase);
  return x;
}

TEST(MetricsFir, KaiserPassAndStopBands) {
  struct Case {
    double fs, fp, fst, A;
    std::size_t taps;
  };
  for (const Case c : {Case{25600, 250, 400, 60, 621}, Case{25600, 50, 80, 60, 3095},
                       Case{1000, 100, 150, 40, 0}}) {
    const FirDesign d = design_lowpass_kaiser(c.fs, c.fp, c.fst, c.A);
    if (c.taps) {
      EXPECT_EQ(d.taps.size(), c.taps);
    }
    ASSERT_EQ(d.taps.size() % 2, 1u);
    double sum = 0;
    for (std::size_t k = 0; k < d.taps.size(); ++k) {
      EXPECT_EQ(d.taps[k], d.taps[d.taps.size() - 1 - k]);
      sum += d.taps[k];
    }
    EXPECT_NEAR(sum, 1.0, 1e-14);
    EXPECT_EQ(d.delay_samples(), (d.taps.size() - 1) / 2);
    double pass = 0, stop = -400;
    for (double f = 0; f <= c.fp; f += c.fp / 200)
      pass = std::max(pass, std::abs(db(std::abs(fir_response(d, f)))));
    for (double f = c.fst; f <= c.fs / 2; f += (c.fs / 2 - c.fst) / 4000)
      stop = std::max(stop, db(std::abs(fir_response(d, f))));
    // Kaiser's formulas are approximate (measured: ripple up to 22 % over the design value,
    // attenuation 0.6 dB short of it): allow 25 % and 1 dB.
    EXPECT_LT(pass, 1.25 * d.ripple_db()) << c.fp;
    EXPECT_LT(stop, -c.A + 1.0) << c.fp;
    std::printf("Kaiser %g->%g Hz at %g Hz, %g dB: %zu taps, delay %zu samples (%.3f ms), "
                "pass ripple %.4f dB (design %.4f), worst stop %.1f dB\n",
                c.fp, c.fst, c.fs, c.A, d.taps.size(), d.delay_samples(), 1e3 * d.delay_s(),
                pass, d.ripple_db(), stop);
  }
  EXPECT_THROW(design_lowpass_kaiser(1000, 300, 200), std::invalid_argument);
  EXPECT_THROW(design_lowpass_kaiser(1000, 100, 600), std::invalid_argument);
  EXPECT_THROW(design_lowpass_kaiser(0, 1, 2), std::invalid_argument);
}

TEST(MetricsFir, StreamingDelayIsNMinus1Over2AndChunkingIsExact) {
  const FirDesign d = design_lowpass_kaiser(1000, 50, 100, 60);
  const std::size_t D = d.delay_samples();
  // Impulse: the response is h itself, peaking at D.
  std::vector<double> imp(3 * D, 0.0), y(3 * D + 1);
  imp[0] = 1;
  FirFilter f(d);
  ASSERT_EQ(f.process(imp.data(), imp.size(), y.data()), imp.size());
  EXPECT_EQ(std::max_element(y.begin(), y.begin() + 3 * D) - y.begin(),
            static_cast<std::ptrdiff_t>(D));
  // A pass-band sine comes out delayed by exactly D samples.
  const auto x = sine(7.0, 1000, 4000);
  std::vector<double> z(4001);
  FirFilter g(d);
  g.process(x.data(), x.size(), z.data());
  for (std::size_t k = 2 * D; k < x.size(); ++k) ASSERT_NEAR(z[k], x[k - D], 2e-3);
  // Chunked == one-shot, with and without decimation.
  for (std::size_t M : {1u, 3u, 8u}) {
    FirFilter one(d, M), chunked(d, M);
    std::vector<double> a(x.size() / M + 2), b(x.size() / M + 2);
    const std::size_t na = one.process(x.data(), x.size(), a.data());
    std::size_t nb = 0;
    std::mt19937 rng(5);
    for (std::size_t i = 0; i < x.size();) {
      const std::size_t n = std::min<std::size_t>(x.size() - i, rng() % 300);
      nb += chunked.process(x.data() + i, n, b.data() + nb);
      i += n;
    }
    ASSERT_EQ(na, nb);
    for (std::size_t k = 0; k < na; ++k) ASSERT_EQ(a[k], b[k]) << M << " " << k;
    if (M == 1) {
      EXPECT_EQ(na, x.size());
    }
  }
}

TEST(MetricsFir, OfflineDelayCompensatedAndForwardBackwardHaveNoDelay) {
  const double fs = 2000;
  const FirDesign d = design_lowpass_kaiser(fs, 40, 80, 60);
  const std::size_t D = d.delay_samples();
  const auto x = sine(5.0, fs, 8000, 0.3);
  const auto hf = sine(300.0, fs, 8000);
  std::vector<double> mix(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) mix[k] = x[k] + hf[k];
  for (Phase p : {Phase::delay_compensated, Phase::forward_backward}) {
    const auto y = lowpass(mix, d, p);
    ASSERT_EQ(y.size(), x.size());
    const double tol = p == Phase::delay_compensated ? 2e-3 : 4e-3;
    for (std::size_t k = 2 * D; k + 2 * D < x.size(); ++k)
      ASSERT_NEAR(y[k], x[k], tol) << static_cast<int>(p) << " at " << k;
  }
  // Constant extension: a pure offset passes unchanged to the very ends.
  const std::vector<double> c(500, 3.25);
  for (double v : lowpass(c, d)) EXPECT_NEAR(v, 3.25, 1e-12);
  std::vector<double> bad = x;
  bad[99] = std::nan("");
  try {
    lowpass(bad, d);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("index 99"), std::string::npos) << e.what();
  }
  EXPECT_THROW(lowpass({}, d), std::invalid_argument);
  FirFilter f(d);
  std::vector<double> out(20);
  bad.resize(10);
  bad[4] = INFINITY;
  EXPECT_THROW(f.process(bad.data(), 10, out.data()), std::invalid_argument);
}

// The filter checks its outputs, not its inputs (NaN/Inf propagate through every
// multiply-add): a bad value anywhere in a chunk must still be caught, by index, with the
// state untouched, including after the chunk's last output and when M exceeds the taps.
TEST(MetricsFir, NonFiniteAnywhereInAChunkIsRefusedAndLeavesTheStateAsItWas) {
  const FirDesign longer = design_lowpass_kaiser(1000, 50, 200, 60);  // 15 taps
  const FirDesign shorter = design_lowpass_kaiser(1000, 100, 500, 20);  // 5 taps
  ASSERT_LT(shorter.taps.size(), 8u);
  for (double h : shorter.taps) ASSERT_TRUE(std::isfinite(h));  // below 21 dB: beta = 0
  const auto x = sine(7.0, 1000, 200);
  for (const FirDesign* d : {&longer, &shorter}) {
    for (std::size_t M : {1u, 4u, 8u, 16u}) {
      for (std::size_t at = 0; at < 37; ++at) {
        for (double bad : {std::nan(""), double(INFINITY), -double(INFINITY)}) {
          FirFilter f(*d, M), clean(*d, M);
          std::vector<double> o1(160), o2(160);
          f.process(x.data(), 13, o1.data());  // a phase that is not 0 mod M
          clean.process(x.data(), 13, o2.data());
          std::vector<double> chunk(x.begin() + 13, x.begin() + 50);
          chunk[at] = bad;
          try {
            f.process(chunk.data(), chunk.size(), o1.data());
            FAIL() << "M " << M << " taps " << d->taps.size() << " bad at " << at;
          } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("at index " + std::to_string(at) + " "), std::string::npos) << e.what();
          }
          const std::size_t n1 = f.process(x.data() + 50, 100, o1.data());
          const std::size_t n2 = clean.process(x.data() + 50, 100, o2.data());
          ASSERT_EQ(n1, n2);
          for (std::size_t k = 0; k < n1; ++k) ASSERT_EQ(o1[k], o2[k]) << M << " " << at << " " << k;
        }
      }
    }
  }
}

// reset(v): the filter as if the input had held v forever, so a constant v comes out as
// its steady output from the first sample (no start transient).
TEST(MetricsFir, ResetToASteadyInputHasNoStartTransient) {
  const FirDesign d = design_lowpass_kaiser(25600, 800, 5600, 60);
  const std::vector<double> c(300, 9.80665);
  for (std::size_t M : {1u, 4u}) {
    FirFilter f(d, M);
    f.reset(9.80665);
    std::vector<double> y(300);
    const std::size_t n = f.process(c.data(), c.size(), y.data());
    for (std::size_t k = 0; k < n; ++k) ASSERT_EQ(y[k], f.steady_output(9.80665)) << k;
    EXPECT_NEAR(f.steady_output(9.80665), 9.80665, 1e-14);
  }
  Decimator dec(25600, 16, 400.0);
  dec.reset(-3.5);
  std::vector<double> y(40);
  const std::vector<double> m(320, -3.5);
  const std::size_t n = dec.process(m.data(), m.size(), y.data());
  ASSERT_EQ(n, 20u);
  for (std::size_t k = 0; k < n; ++k) ASSERT_NEAR(y[k], -3.5, 1e-14) << k;
}

TEST(MetricsDecimator, RejectsAliasesKeepsPassBandAndStatesItsDelay) {
  const double fs = 25600;
  const std::size_t M = 16;
  Decimator dec(fs, M, 250.0);
  ASSERT_EQ(dec.stages().size(), 2u);
  EXPECT_DOUBLE_EQ(dec.output_rate(), 1600.0);
  std::printf("decimator 25.6 kHz / 16: stage taps %zu, %zu; delay %zu input samples (%.3f ms)\n",
              dec.stages()[0].taps.size(), dec.stages()[1].taps.size(),
              dec.delay_input_samples(), 1e3 * dec.delay_s());
  const std::size_t n = 25600 * 2;
  const auto x = sine(20.0, fs, n);
  std::vector<double> y(n / M + 1);
  const std::size_t k = dec.process(x.data(), n, y.data());
  ASSERT_EQ(k, n / M);
  const std::size_t D = dec.delay_input_samples();
  for (std::size_t i = 200; i < k; ++i) {
    const double t = (static_cast<double>(i * M) - static_cast<double>(D)) / fs;
    ASSERT_NEAR(y[i], std::sin(2 * pi * 20.0 * t), 3e-3) << i;
  }
  // 1500 Hz would alias to 100 Hz at 1.6 kHz: gone to -60 dB.
  Decimator d2(fs, M, 250.0);
  const auto a = sine(1500.0, fs, n);
  d2.process(a.data(), n, y.data());
  double peak = 0;
  for (std::size_t i = 200; i < k; ++i) peak = std::max(peak, std::abs(y[i]));
  EXPECT_LT(peak, 1.2e-3);
  EXPECT_THROW(Decimator(fs, 16, 900.0), std::invalid_argument);
}

// The decimation-friendly pipeline (x16 to 1.6 kHz, then Wk) gives the a_w of the
// full-rate one on broadband noise.
TEST(MetricsDecimator, WeightedRmsAgreesWithFullRate) {
  const double fs = 25600;
  const std::size_t n = 25600 * 12, M = 16;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(n);
  for (auto& v : x) v = g(rng);
  const ComfortMetrics full = weighted_comfort_metrics(x, Weighting::Wk, fs);
  Decimator dec(fs, M, 250.0);
  std::vector<double> lo(n / M + 1);
  lo.resize(dec.process(x.data(), n, lo.data()));
  const ComfortMetrics low = weighted_comfort_metrics(lo, Weighting::Wk, fs / M);
  EXPECT_NEAR(low.aw / full.aw, 1.0, 5e-3);
  EXPECT_NEAR(low.vdv / full.vdv, 1.0, 2e-2);
  std::printf("a_w full rate %.6f, decimated %.6f; VDV %.6f vs %.6f\n", full.aw, low.aw,
              full.vdv, low.vdv);
}

TEST(MetricsPreprocess, RemoveMeanCancelsLargeOffsets) {
  auto x = sine(3.0, 100.0, 1000);  // 30 whole periods: mean 0
  for (auto& v : x) v += 1e6;
  const double m = remove_mean(x);
  EXPECT_NEAR(m, 1e6, 1e-8);
  double s = 0;
  for (double v : x) s += v;
  EXPECT_NEAR(s / x.size(), 0.0, 1e-10);
  std::vector<double> none;
  EXPECT_THROW(remove_mean(none), std::invalid_argument);
}

TEST(MetricsPreprocess, SegmentByTimeAndDistance) {
  SampleRange r = select_time(1000, 100.0, 1.0, 2.5);
  EXPECT_EQ(r.begin, 100u);
  EXPECT_EQ(r.end, 250u);
  r = select_time(1000, 100.0, 11.0, 12.0, 10.0);  // record starts at t = 10 s
  EXPECT_EQ(r.begin, 100u);
  EXPECT_EQ(r.end, 200u);
  r = select_time(1000, 100.0, -5.0, 100.0);  // clamped to the record
  EXPECT_EQ(r.begin, 0u);
  EXPECT_EQ(r.end, 1000u);
  EXPECT_THROW(select_time(1000, 100.0, 20.0, 30.0), std::invalid_argument);
  EXPECT_THROW(select_time(1000, 100.0, 2.0, 1.0), std::invalid_argument);
  EXPECT_THROW(select_time(1000, 0.0, 0.0, 1.0), std::invalid_argument);

  // 2 m/s at 100 Hz: s_k = 0.02 k; [1, 3) m is samples [50, 150).
  const std::vector<double> v(400, 2.0);
  r = select_distance_by_speed(v, 100.0, 1.0, 3.0);
  EXPECT_EQ(r.begin, 50u);
  EXPECT_EQ(r.end, 150u);
  // Reversing counts as travel (|v|).
  std::vector<double> back(400, -2.0);
  EXPECT_EQ(select_distance_by_speed(back, 100.0, 1.0, 3.0).begin, 50u);
  std::vector<double> pos(100);
  for (std::size_t k = 0; k < pos.size(); ++k) pos[k] = 0.5 * k;
  r = select_distance_by_position(pos, 10.0, 20.0);
  EXPECT_EQ(r.begin, 20u);
  EXPECT_EQ(r.end, 40u);
  pos[60] = 1.0;
  try {
    select_distance_by_position(pos, 10.0, 20.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("index 60"), std::string::npos) << e.what();
  }
  std::vector<double> badv(10, 1.0);
  badv[3] = std::nan("");
  EXPECT_THROW(select_distance_by_speed(badv, 10.0, 0.0, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace twin::metrics
