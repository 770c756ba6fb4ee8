// Validation metrics: the acceptance values of Sprague-Geers, Theil and Russell, the
// identities between them (UM + US + UC = 1, RP = P), resampling, and refusal of bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "twin/metrics/validation.hpp"

#include "test_support.hpp"

namespace twin::metrics {
namespace {

using twin::test::expect_refusal;

constexpr double pi = std::numbers::pi;

// A sine of 1 Hz sampled at fs over `periods` whole periods (no duplicated end point).
std::vector<double> sine(double fs, int periods, double phase_deg = 0.0, double amplitude = 1.0) {
  const std::size_t n = static_cast<std::size_t>(fs * periods);
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = amplitude * std::sin(2.0 * pi * static_cast<double>(i) / fs + phase_deg * pi / 180.0);
  }
  return v;
}


TEST(metrics_validation, ScaledModelGivesTheAcceptanceValues) {
  const auto m = sine(1000.0, 3, 10.0);
  std::vector<double> c(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) c[i] = 1.1 * m[i];
  const ValidationMetrics r = compare(m, c);
  EXPECT_EQ(r.samples, m.size());
  EXPECT_NEAR(r.sg_magnitude, 0.100, 1e-12);
  EXPECT_NEAR(r.sg_phase, 0.0, 1e-7);  // acos near 1 loses half the digits
  EXPECT_NEAR(r.sg_combined, 0.100, 1e-6);
  EXPECT_NEAR(r.theil_u, 0.1 / 2.1, 1e-12);
  EXPECT_NEAR(r.theil_u, 0.0476, 5e-5);
  EXPECT_NEAR(r.russell_magnitude, std::log10(1.0 + 0.21 / 1.1), 1e-12);
  EXPECT_NEAR(r.russell_magnitude, 0.0759, 5e-5);
  EXPECT_NEAR(r.russell_phase, 0.0, 1e-7);
  EXPECT_NEAR(r.russell_comprehensive, std::sqrt(pi / 4.0) * r.russell_magnitude, 1e-6);
  EXPECT_NEAR(r.pearson_r, 1.0, 1e-12);
  EXPECT_TRUE(r.undefined.empty());
  // Pure amplitude error of a zero-mean trace: no bias, all variance (s_c - s_m = 0.1 s_m
  // and MSE = 0.01 mean m^2 = (0.1 s_m)^2).
  EXPECT_NEAR(r.theil_um, 0.0, 1e-12);
  EXPECT_NEAR(r.theil_us, 1.0, 1e-9);
  EXPECT_NEAR(r.theil_uc, 0.0, 1e-9);
}

TEST(metrics_validation, PhaseShiftOf18DegreesGivesPhaseErrorOneTenth) {
  const auto m = sine(720.0, 5);
  const auto c = sine(720.0, 5, 18.0);
  const ValidationMetrics r = compare(m, c);
  EXPECT_NEAR(r.sg_phase, 0.100, 1e-12);
  EXPECT_NEAR(r.sg_magnitude, 0.0, 1e-12);
  EXPECT_NEAR(r.sg_combined, 0.100, 1e-12);
  EXPECT_NEAR(r.russell_phase, 0.100, 1e-12);
  EXPECT_NEAR(r.russell_magnitude, 0.0, 1e-12);
  EXPECT_NEAR(r.russell_comprehensive, std::sqrt(pi / 4.0) * 0.1, 1e-12);
  EXPECT_NEAR(r.pearson_r, std::cos(18.0 * pi / 180.0), 1e-12);
  // Same energy, different phase: everything is covariance.
  EXPECT_NEAR(r.theil_uc, 1.0, 1e-9);
}

TEST(metrics_validation, ErrorsAndNormalisers) {
  // m = 2 + sin, c = m + 0.5: constant error.
  auto m = sine(100.0, 2);
  std::vector<double> c(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    m[i] += 2.0;
    c[i] = m[i] + 0.5;
  }
  const auto by_range = compare(m, c);
  EXPECT_EQ(by_range.normaliser, Normaliser::range);
  EXPECT_NEAR(by_range.mean_error, 0.5, 1e-12);
  EXPECT_NEAR(by_range.max_abs_error, 0.5, 1e-12);
  EXPECT_NEAR(by_range.rmse, 0.5, 1e-12);
  EXPECT_NEAR(by_range.normaliser_value, 2.0, 1e-3);  // the sampled sine reaches +-1 at 25, 75
  EXPECT_NEAR(by_range.nrmse, 0.25, 1e-3);
  const auto by_mean = compare(m, c, {Normaliser::abs_mean});
  EXPECT_NEAR(by_mean.nrmse, 0.25, 1e-12);
  const auto by_rms = compare(m, c, {Normaliser::rms});
  EXPECT_NEAR(by_rms.nrmse, 0.5 / std::sqrt(4.0 + 0.5), 1e-12);
  // A pure offset is pure bias.
  EXPECT_NEAR(by_range.theil_um, 1.0, 1e-9);
  EXPECT_NEAR(by_range.theil_us + by_range.theil_uc, 0.0, 1e-9);
}

TEST(metrics_validation, TheilProportionsSumToOne) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (int trial = 0; trial < 5; ++trial) {
    const auto m = sine(200.0, 4, 7.0 * trial, 1.0 + trial);
    std::vector<double> c(m.size());
    for (std::size_t i = 0; i < m.size(); ++i) {
      c[i] = 0.8 * m[i] + 0.1 * trial + noise(rng);
    }
    const auto r = compare(m, c);
    EXPECT_NEAR(r.theil_um + r.theil_us + r.theil_uc, 1.0, 1e-12) << trial;
    EXPECT_GE(r.theil_um, 0.0);
    EXPECT_GE(r.theil_us, 0.0);
    EXPECT_GE(r.theil_uc, 0.0);
    EXPECT_GT(r.theil_u, 0.0);
    EXPECT_LT(r.theil_u, 1.0);
  }
}

TEST(metrics_validation, LongSeriesWithOffsetKeepsItsDigits) {
  // 10^6 samples of 1000 + sin with a 1e-3 offset error. Centred moments and compensated
  // sums keep the bias proportion and the correlation to many digits.
  const std::size_t n = 1'000'000;
  std::vector<double> m(n), c(n);
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = 1000.0 + std::sin(2.0 * pi * static_cast<double>(i) / 1000.0);
    c[i] = m[i] + 1e-3;
  }
  const auto r = compare(m, c);
  EXPECT_NEAR(r.mean_error, 1e-3, 1e-12);
  EXPECT_NEAR(r.rmse, 1e-3, 1e-12);
  EXPECT_NEAR(r.theil_um, 1.0, 1e-6);
  EXPECT_NEAR(r.pearson_r, 1.0, 1e-12);
  EXPECT_NEAR(r.sg_magnitude, 1e-6, 1e-9);  // sqrt(mean (m + d)^2 / mean m^2) - 1 ~ d / 1000
}

TEST(metrics_validation, CompensatedSumBeatsNaiveSum) {
  CompensatedSum s;
  double naive = 0.0;
  s.add(1e16);
  naive += 1e16;
  for (int i = 0; i < 1000; ++i) {
    s.add(1.0);
    naive += 1.0;
  }
  s.add(-1e16);
  naive += -1e16;
  EXPECT_EQ(s.value(), 1000.0);
  EXPECT_NE(naive, 1000.0);
}

TEST(metrics_validation, UndefinedMetricsAreNaNWithAReason) {
  const auto m = sine(100.0, 1);
  const std::vector<double> zero(m.size(), 0.0);
  const auto r = compare(m, zero);
  EXPECT_DOUBLE_EQ(r.sg_magnitude, -1.0);
  EXPECT_TRUE(std::isnan(r.sg_phase));
  EXPECT_TRUE(std::isnan(r.russell_magnitude));
  EXPECT_TRUE(std::isnan(r.pearson_r));
  EXPECT_NEAR(r.theil_u, 1.0, 1e-12);
  EXPECT_FALSE(r.undefined.empty());
  const auto same = compare(m, m);
  EXPECT_EQ(same.rmse, 0.0);
  EXPECT_EQ(same.theil_u, 0.0);
  EXPECT_TRUE(std::isnan(same.theil_um));
  EXPECT_EQ(same.sg_magnitude, 0.0);
}

TEST(metrics_validation, RefusesBadInput) {
  const auto m = sine(100.0, 1);
  auto bad = m;
  bad[17] = std::numeric_limits<double>::quiet_NaN();
  expect_refusal([&] { compare(m, bad); }, {"model[17]", "NaN"});
  bad[17] = std::numeric_limits<double>::infinity();
  expect_refusal([&] { compare(bad, m); }, {"measured[17]", "+Inf"});
  const std::vector<double> shorter(m.begin(), m.end() - 1);
  expect_refusal([&] { compare(m, shorter); }, {"100", "99"});
  const std::vector<double> one{1.0};
  expect_refusal([&] { compare(one, one); }, {"at least 2"});
  const std::vector<double> zero(m.size(), 0.0);
  expect_refusal([&] { compare(zero, m); }, {"zero energy"});
  const std::vector<double> level(m.size(), 3.0);
  expect_refusal([&] { compare(level, m); }, {"range", "constant"});
  EXPECT_NO_THROW(compare(level, m, {Normaliser::abs_mean}));
  expect_refusal([&] { compare(m, m, {Normaliser::abs_mean}); }, {"abs_mean", "zero"});
}

TEST(metrics_validation, TimeBaseIsChecked) {
  const auto m = sine(100.0, 1);
  std::vector<double> t(m.size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = 0.01 * static_cast<double>(i);
  EXPECT_NO_THROW(compare(t, m, m));
  auto t2 = t;
  t2[40] = t2[39];
  expect_refusal([&] { compare(t2, m, m); }, {"not strictly increasing", "index 40"});
  auto t3 = t;
  t3[60] += 0.004;
  expect_refusal([&] { compare(t3, m, m); }, {"not uniform", "index 60"});
  EXPECT_NEAR(check_uniform_time(t, "t", "test"), 0.01, 1e-15);
}

TEST(metrics_validation, ResampleLinear) {
  const std::vector<double> ts{0.0, 1.0, 2.0, 4.0};
  const std::vector<double> vs{0.0, 10.0, 20.0, 0.0};
  const std::vector<double> td{0.0, 0.5, 1.0, 3.0, 4.0};
  const auto v = resample_linear(ts, vs, td);
  ASSERT_EQ(v.size(), 5u);
  EXPECT_DOUBLE_EQ(v[0], 0.0);
  EXPECT_DOUBLE_EQ(v[1], 5.0);
  EXPECT_DOUBLE_EQ(v[2], 10.0);
  EXPECT_DOUBLE_EQ(v[3], 10.0);
  EXPECT_DOUBLE_EQ(v[4], 0.0);
  // Within the tolerance the end value is held; beyond it the call is refused.
  const std::vector<double> edge{-0.01, 4.01};
  const auto held = resample_linear(ts, vs, edge, 0.02);
  EXPECT_DOUBLE_EQ(held[0], 0.0);
  EXPECT_DOUBLE_EQ(held[1], 0.0);
  expect_refusal([&] { resample_linear(ts, vs, edge, 0.005); }, {"target time[0]", "outside"});
  const std::vector<double> flat{0.0, 1.0, 1.0, 4.0};
  expect_refusal([&] { resample_linear(flat, vs, td); }, {"source time", "index 2"});
}

}  // namespace
// The streaming accumulator equals compare() to 1e-12 (relative; absolute near zero) on
// seeded series, with an offset, for every normaliser, fed one pair or a span at a time.
TEST(metrics_validation, AccumulatorEqualsCompare) {
  std::mt19937_64 rng(20261216);
  std::normal_distribution<double> g(0.0, 1.0);
  for (const double offset : {0.0, 9.80665, 1000.0}) {
    const std::size_t n = 200000;
    std::vector<double> m(n), c(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / 1000.0;
      m[i] = offset + std::sin(2 * pi * 3 * t) + 0.3 * g(rng);
      c[i] = offset * 1.01 + 1.05 * std::sin(2 * pi * 3 * t - 0.1) + 0.2 * g(rng);
    }
    for (const auto norm : {Normaliser::range, Normaliser::rms, Normaliser::abs_mean}) {
      if (offset == 0.0 && norm == Normaliser::abs_mean) continue;
      const CompareOptions opt{norm};
      const auto ref = compare(m, c, opt);
      ValidationAccumulator one, span;
      for (std::size_t i = 0; i < n; ++i) one.add(m[i], c[i]);
      span.add(std::span<const double>(m).first(n / 3), std::span<const double>(c).first(n / 3));
      span.add(std::span<const double>(m).subspan(n / 3), std::span<const double>(c).subspan(n / 3));
      for (const auto* acc : {&one, &span}) {
        const auto r = acc->metrics(opt);
        ASSERT_EQ(r.samples, ref.samples);
        const auto near = [](double a, double b, const char* what) {
          EXPECT_LE(std::abs(a - b), 1e-12 * std::max(1.0, std::abs(b))) << what << ": " << a << " vs " << b;
        };
        near(r.mean_error, ref.mean_error, "mean_error");
        EXPECT_EQ(r.max_abs_error, ref.max_abs_error);
        near(r.rmse, ref.rmse, "rmse");
        near(r.nrmse, ref.nrmse, "nrmse");
        near(r.normaliser_value, ref.normaliser_value, "normaliser");
        near(r.theil_u, ref.theil_u, "theil_u");
        near(r.theil_um, ref.theil_um, "theil_um");
        near(r.theil_us, ref.theil_us, "theil_us");
        near(r.theil_uc, ref.theil_uc, "theil_uc");
        near(r.psi_mm / n, ref.psi_mm / n, "psi_mm");
        near(r.psi_cc / n, ref.psi_cc / n, "psi_cc");
        near(r.psi_mc / n, ref.psi_mc / n, "psi_mc");
        near(r.sg_magnitude, ref.sg_magnitude, "sg_m");
        near(r.sg_phase, ref.sg_phase, "sg_p");
        near(r.sg_combined, ref.sg_combined, "sg_c");
        near(r.russell_magnitude, ref.russell_magnitude, "rm");
        near(r.russell_phase, ref.russell_phase, "rp");
        near(r.russell_comprehensive, ref.russell_comprehensive, "rc");
        near(r.pearson_r, ref.pearson_r, "pearson");
      }
    }
  }
}

TEST(metrics_validation, AccumulatorRefusesAsCompare) {
  ValidationAccumulator a;
  EXPECT_THROW(a.metrics(), std::invalid_argument);  // fewer than 2
  a.add(0.0, 1.0);
  EXPECT_THROW(a.add(std::nan(""), 1.0), std::invalid_argument);
  EXPECT_EQ(a.samples(), 1u);
  a.add(0.0, 2.0);
  expect_refusal([&] { a.metrics(); }, {"zero energy"});
  ValidationAccumulator k;
  k.add(1.0, 1.0);
  k.add(1.0, 2.0);
  expect_refusal([&] { k.metrics(); }, {"constant"});
  const auto r = k.metrics({Normaliser::rms});
  EXPECT_TRUE(std::isnan(r.pearson_r));
}

}  // namespace twin::metrics
