// ISO 2631-1 evaluation: sine identities, running r.m.s. forms, MTVV/VDV/crest flags,
// chunking and live-versus-offline identity, round-off over 1e7 samples, vector sums,
// Annex C bands, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "twin/metrics/comfort.hpp"

namespace twin::metrics {
namespace {

constexpr double pi = std::numbers::pi;

void expect_identical(const ComfortMetrics& a, const ComfortMetrics& b) {
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.aw, b.aw);
  EXPECT_EQ(a.running_linear, b.running_linear);
  EXPECT_EQ(a.running_exponential, b.running_exponential);
  EXPECT_EQ(a.mtvv_linear, b.mtvv_linear);
  EXPECT_EQ(a.mtvv_exponential, b.mtvv_exponential);
  EXPECT_EQ(a.vdv, b.vdv);
  EXPECT_EQ(a.msdv, b.msdv);
  EXPECT_EQ(a.peak, b.peak);
  EXPECT_EQ(a.vdv_ratio, b.vdv_ratio);
}

std::vector<double> sine(double A, double f, double fs, std::size_t n) {
  std::vector<double> x(n);
  for (std::size_t k = 0; k < n; ++k) x[k] = A * std::sin(2 * pi * f * k / fs);
  return x;
}

// A sine of amplitude A at f through the digital weighting, after its transient:
// a_w = |W(f)| A / sqrt 2, crest sqrt 2, VDV / (a_w T^1/4) = (3/8)^(1/4) sqrt 2 = 1.1067,
// running r.m.s. of the stationary sine = a_w.
TEST(MetricsComfort, SineThroughWeightingGivesTheClosedForms) {
  const double fs = 1000, A = 2.5;
  struct Case {
    Weighting w;
    double f;
  };
  for (const Case c : {Case{Weighting::Wk, 5.0}, Case{Weighting::Wd, 2.0},
                       Case{Weighting::Wk, 12.5}, Case{Weighting::Wb, 8.0}}) {
    WeightingFilter filt(c.w, fs);
    const std::size_t settle = 20 * 1000, keep = 40 * 1000;  // 20 s, then 40 s
    const auto x = sine(A, c.f, fs, settle + keep);
    std::vector<double> y(x.size());
    filt.process(x.data(), y.data(), x.size());
    ComfortAccumulator acc(fs);
    acc.add(y.data() + settle, keep);
    const ComfortMetrics m = acc.metrics();
    const double expect = std::abs(filt.response(c.f)) * A / std::sqrt(2.0);
    EXPECT_NEAR(m.aw / expect, 1.0, 1e-6) << to_string(c.w) << " " << c.f;
    EXPECT_NEAR(m.aw / (std::abs(analog_response(c.w, c.f)) * A / std::sqrt(2.0)), 1.0, 0.0035);
    EXPECT_NEAR(m.crest_factor, std::sqrt(2.0), 2e-3);
    EXPECT_NEAR(m.vdv_ratio, std::pow(3.0 / 8.0, 0.25) * std::sqrt(2.0), 1e-5);
    EXPECT_NEAR(m.vdv_ratio, 1.1067, 5e-5);
    EXPECT_NEAR(m.running_linear / m.aw, 1.0, 1e-6);
    EXPECT_NEAR(m.mtvv_linear / m.aw, 1.0, 1e-6);  // window is whole periods: flat
    EXPECT_NEAR(m.mtvv, m.mtvv_linear, 0.0);
    // Exponential: ripple at 2f of relative size ~ 1 / (2 (2 pi 2f) tau) on a_w^2.
    const double ripple = 1.0 / (4 * pi * 2 * c.f);
    EXPECT_NEAR(m.running_exponential / m.aw, 1.0, ripple);
    EXPECT_NEAR(m.mtvv_exponential / m.aw, 1.0, ripple);
    EXPECT_NEAR(m.msdv, m.aw * std::sqrt(m.duration_s), 1e-9 * m.msdv);
    EXPECT_FALSE(m.additional_methods_apply);
    EXPECT_DOUBLE_EQ(m.duration_s, 40.0);
  }
}

TEST(MetricsComfort, ExponentialFormIsEq3) {
  // Constant a^2 = 1 from t = 0: a_w(t)^2 = 1 - exp(-t/tau) (sampled, step dt).
  const double fs = 200, tau = 0.5;
  ComfortAccumulator acc(fs, {tau, RunningRms::exponential});
  std::vector<double> one(150, 1.0);
  acc.add(one);
  const double t = 150 / fs;
  EXPECT_NEAR(acc.metrics().running_exponential, std::sqrt(1 - std::exp(-t / tau)), 1e-12);
  EXPECT_EQ(acc.metrics().mtvv, acc.metrics().mtvv_exponential);
  // Linear window: N = round(tau fs) = 100 samples: after 150 samples it is full.
  EXPECT_NEAR(acc.metrics().running_linear, 1.0, 1e-15);
  // Before it is full it is zero-padded: 50 ones of 100.
  ComfortAccumulator half(fs, {tau});
  half.add(one.data(), 50);
  EXPECT_NEAR(half.metrics().running_linear, std::sqrt(0.5), 1e-15);
}

TEST(MetricsComfort, BurstsSetMtvvAndVdvFlagsSpikesSetCrest) {
  const double fs = 500;
  // 20 s of unit-amplitude 4 Hz, with 1 s at amplitude 4 in the middle.
  auto x = sine(1.0, 4.0, fs, 20 * 500);
  for (std::size_t k = 10 * 500; k < 11 * 500; ++k) x[k] *= 4;
  const ComfortMetrics m = comfort_metrics(x, fs);
  EXPECT_NEAR(m.mtvv_linear, 4 / std::sqrt(2.0), 1e-9);
  EXPECT_GT(m.mtvv_ratio, mtvv_ratio_limit);
  EXPECT_TRUE(m.mtvv_ratio_above_1_5);
  EXPECT_TRUE(m.additional_methods_apply);
  // One spike of 100 in 100 s of unit noise-free sine: crest ~ 141.
  auto s = sine(1.0, 4.0, fs, 100 * 500);
  s[777] = 100;
  const ComfortMetrics ms = comfort_metrics(s, fs);
  EXPECT_TRUE(ms.crest_above_9);
  EXPECT_TRUE(ms.vdv_ratio_above_1_75);
  EXPECT_DOUBLE_EQ(ms.peak, 100.0);
}

TEST(MetricsComfort, ChunkedLiveEqualsOfflineBitForBit) {
  const double fs = 800;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(30011);
  for (auto& v : x) v = g(rng) * (1 + 0.5 * std::sin(v));
  const ComfortMetrics offline = comfort_metrics(x, fs);
  ComfortAccumulator live(fs);
  std::mt19937 cr(9);
  for (std::size_t i = 0; i < x.size();) {
    const std::size_t n = std::min<std::size_t>(x.size() - i, cr() % 1500);
    live.add(x.data() + i, n);
    i += n;
  }
  expect_identical(offline, live.metrics());
  // A bank of 3 channels gives each channel what a single accumulator gives.
  ComfortAccumulatorBank bank(3, fs);
  std::vector<double> inter(3 * x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    inter[3 * k] = x[k];
    inter[3 * k + 1] = -2 * x[k];
    inter[3 * k + 2] = x[x.size() - 1 - k];
  }
  bank.add(inter.data(), 1000);
  bank.add(inter.data() + 3000, x.size() - 1000);
  expect_identical(bank.metrics(0), offline);
  std::vector<double> x1(x.size()), x2(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) x1[k] = -2 * x[k], x2[k] = x[x.size() - 1 - k];
  expect_identical(bank.metrics(1), comfort_metrics(x1, fs));
  expect_identical(bank.metrics(2), comfort_metrics(x2, fs));
  // The unweighted convenience path is the filter followed by the same accumulator.
  WeightingFilter filt(Weighting::Wk, fs);
  std::vector<double> y(x.size());
  filt.process(x.data(), y.data(), x.size());
  expect_identical(weighted_comfort_metrics(x, Weighting::Wk, fs), comfort_metrics(y, fs));
}

// 1e7 samples: loud (a ~ 1e3) for the first half, quiet (a ~ 1e-3) after. A plain running
// sum keeps the loud half's round-off (~1e-4 absolute) against a quiet window sum of ~1e-3;
// the recomputed one matches the exact last-window r.m.s.
TEST(MetricsComfort, RunningSumDoesNotDriftOver1e7Samples) {
  const double fs = 1000;
  const std::size_t total = 10'000'000, N = 1000, chunk = 65536;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ComfortAccumulator acc(fs);
  std::vector<double> buf(chunk), last(N);
  double naive = 0;
  std::vector<double> naive_ring(N, 0.0);
  std::size_t pos = 0;
  for (std::size_t i = 0; i < total; i += chunk) {
    const std::size_t n = std::min(chunk, total - i);
    for (std::size_t k = 0; k < n; ++k) {
      const double a = (i + k) < total / 2 ? 1e3 : 1e-3;
      buf[k] = a * u(rng);
      naive += buf[k] * buf[k] - naive_ring[pos];
      naive_ring[pos] = buf[k] * buf[k];
      pos = (pos + 1) % N;
    }
    acc.add(buf.data(), n);
  }
  long double exact = 0;
  for (double v : naive_ring) exact += static_cast<long double>(v);
  const double rms_exact = std::sqrt(static_cast<double>(exact) / N);
  const double got = acc.metrics().running_linear;
  EXPECT_NEAR(got / rms_exact, 1.0, 1e-12);
  const double naive_rms = std::sqrt(std::max(0.0, naive) / N);
  EXPECT_GT(std::abs(naive_rms / rms_exact - 1.0), 1e-6) << "the test would not see drift";
  std::printf("after 1e7 samples: recomputed %.15g, exact %.15g, naive running sum %.15g\n",
              got, rms_exact, naive_rms);
  // Overall a_w against a long-double reference is not needed to the last bit, but the
  // block sums keep it close: the loud half dominates.
  EXPECT_EQ(acc.metrics().samples, static_cast<std::int64_t>(total));
}

TEST(MetricsComfort, BadInputIsRejectedWholeAndNamed) {
  const double fs = 100;
  ComfortAccumulator acc(fs), ref(fs);
  auto x = sine(1.0, 3.0, fs, 500);
  acc.add(x.data(), 250);
  ref.add(x.data(), 250);
  std::vector<double> bad(x.begin() + 250, x.end());
  bad[17] = std::nan("");
  try {
    acc.add(bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("index 17 of the chunk"), std::string::npos) << m;
    EXPECT_NE(m.find("sample 267"), std::string::npos) << m;
    EXPECT_NE(m.find("nan"), std::string::npos) << m;
  }
  bad[17] = INFINITY;
  EXPECT_THROW(acc.add(bad), std::invalid_argument);
  expect_identical(acc.metrics(), ref.metrics());
  acc.add(x.data() + 250, 250);
  ref.add(x.data() + 250, 250);
  expect_identical(acc.metrics(), ref.metrics());

  ComfortAccumulatorBank bank(2, fs);
  std::vector<double> two = {1, 2, 3, INFINITY};
  try {
    bank.add(two.data(), 2);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("channel 1"), std::string::npos) << e.what();
  }
  EXPECT_EQ(bank.frames(), 0);

  for (double r : {0.0, -5.0, std::nan(""), double{INFINITY}, 0.5})
    EXPECT_THROW(ComfortAccumulator{r}, std::invalid_argument) << r;
  try {
    ComfortAccumulator low(0.5);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("too low"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ComfortAccumulator(100, {0.0}), std::invalid_argument);
  EXPECT_THROW(comfort_metrics({}, 100), std::invalid_argument);
  EXPECT_THROW(weighted_comfort_metrics({}, Weighting::Wk, 1000), std::invalid_argument);
  EXPECT_EQ(ComfortAccumulator(100).metrics().samples, 0);
  EXPECT_THROW(bank.metrics(2), std::out_of_range);
  // A NaN in an unweighted record is named with its offset in the record.
  std::vector<double> rec(20000, 0.0);
  rec[12345] = std::nan("");
  try {
    weighted_comfort_metrics(rec, Weighting::Wd, 1000);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("sample 12345"), std::string::npos) << m;
  }
}

TEST(MetricsVectorSum, HealthAndComfortFactors) {
  EXPECT_NEAR(vector_sum(Assessment::health, Location::seat_surface, {1.0, 1.0, 1.0}),
              std::sqrt(1.96 + 1.96 + 1.0), 1e-15);
  AxisValues seat{0.3, 0.4, 0.5, 1.0, 1.0, 1.0};
  EXPECT_NEAR(vector_sum(Assessment::comfort, Location::seat_surface, seat),
              std::sqrt(0.09 + 0.16 + 0.25 + 0.63 * 0.63 + 0.16 + 0.04), 1e-15);
  EXPECT_NEAR(vector_sum(Assessment::comfort, Location::seat_back, {1, 1, 1}),
              std::sqrt(0.64 + 0.25 + 0.16), 1e-15);
  EXPECT_NEAR(vector_sum(Assessment::comfort, Location::feet, {1, 1, 1}),
              std::sqrt(0.0625 + 0.0625 + 0.16), 1e-15);
  const auto t = axis_weightings(Assessment::health, Location::seat_surface);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].weighting, Weighting::Wd);
  EXPECT_EQ(t[2].weighting, Weighting::Wk);
  EXPECT_EQ(axis_weightings(Assessment::comfort, Location::recumbent_pelvis)[0].weighting,
            Weighting::Wk);
  EXPECT_THROW(axis_weightings(Assessment::health, Location::feet), std::invalid_argument);
  // A rotational value where the table has none is a mistake, not silently dropped.
  EXPECT_THROW(vector_sum(Assessment::health, Location::seat_surface, {1, 1, 1, 0.5}),
               std::invalid_argument);
  EXPECT_NEAR(overall_total(std::vector<double>{0.3, 0.4}), 0.5, 1e-15);
  EXPECT_THROW(vector_sum(std::vector<double>{1.0}, std::vector<double>{-1.0}),
               std::invalid_argument);
}

TEST(MetricsAnnexC, CutPointsAreGeometricMeansOfTheOverlaps) {
  const auto& c = comfort_cut_points();
  EXPECT_DOUBLE_EQ(c[0], 0.315);
  EXPECT_NEAR(c[1], 0.5612, 5e-5);
  EXPECT_NEAR(c[2], 0.8944, 5e-5);
  EXPECT_NEAR(c[3], 1.4142, 5e-5);
  EXPECT_NEAR(c[4], 2.2361, 5e-5);
  using R = ComfortReaction;
  EXPECT_EQ(comfort_reaction(0.0), R::not_uncomfortable);
  EXPECT_EQ(comfort_reaction(0.3149), R::not_uncomfortable);
  EXPECT_EQ(comfort_reaction(0.315), R::a_little_uncomfortable);
  EXPECT_EQ(comfort_reaction(0.56), R::a_little_uncomfortable);
  EXPECT_EQ(comfort_reaction(c[1]), R::fairly_uncomfortable);
  EXPECT_EQ(comfort_reaction(0.89), R::fairly_uncomfortable);
  EXPECT_EQ(comfort_reaction(0.9), R::uncomfortable);
  EXPECT_EQ(comfort_reaction(1.41), R::uncomfortable);
  EXPECT_EQ(comfort_reaction(1.5), R::very_uncomfortable);
  EXPECT_EQ(comfort_reaction(2.2), R::very_uncomfortable);
  EXPECT_EQ(comfort_reaction(2.3), R::extremely_uncomfortable);
  EXPECT_EQ(comfort_reaction(40.0), R::extremely_uncomfortable);
  EXPECT_EQ(to_string(R::a_little_uncomfortable), "a little uncomfortable");
  EXPECT_THROW(comfort_reaction(-0.1), std::invalid_argument);
  EXPECT_THROW(comfort_reaction(std::nan("")), std::invalid_argument);
  // The scooter of DESIGN.md: 4.0 m/s^2 over the bumps is extremely uncomfortable.
  EXPECT_EQ(comfort_reaction(4.007), R::extremely_uncomfortable);
}

}  // namespace
}  // namespace twin::metrics
