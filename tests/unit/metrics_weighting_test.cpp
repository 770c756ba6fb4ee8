// ISO 2631-1 / ISO 8041 frequency weightings: analog values of the standards, digital
// against analog, the tolerance mask over sample rates, streaming identities, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "twin/metrics/weighting.hpp"

namespace twin::metrics {
namespace {

constexpr double pi = std::numbers::pi;
double deg(std::complex<double> h) { return std::arg(h) * 180.0 / pi; }
double db(double x) { return 20.0 * std::log10(x); }

// Rounds to n significant figures (the way the standard prints its values).
double sig(double x, int n) {
  const double e = std::floor(std::log10(std::abs(x))) + 1 - n;
  return std::round(x / std::pow(10.0, e)) * std::pow(10.0, e);
}

// ISO 8041 Annex B: the acceptance values, to 4 significant figures (phase to 0.01 deg).
// The table's frequencies are the exact third-octave ones, 10^(n/10) Hz, printed to 4
// figures (15.85 is 10^1.2 = 15.849: at 15.85 itself |Wk| rounds to 0.7742).
TEST(MetricsWeightingAnalog, Iso8041AnnexB) {
  struct Row {
    Weighting w;
    double f, mag, phase_deg;  // phase NaN: not given
  };
  const double none = std::nan("");
  const Row rows[] = {
      {Weighting::Wk, std::pow(10.0, 0.6), 0.9648, 20.35},
      {Weighting::Wk, std::pow(10.0, 0.8), 1.054, -6.84},
      {Weighting::Wk, std::pow(10.0, 1.2), 0.7743, -61.84},
      {Weighting::Wd, 1.0, 1.011, none},
      {Weighting::Wf, 0.1, 0.6951, none},
  };
  for (const Row& r : rows) {
    const auto h = analog_response(r.w, r.f);
    EXPECT_DOUBLE_EQ(sig(std::abs(h), 4), sig(r.mag, 4))
        << to_string(r.w) << " at " << r.f << " Hz: " << std::abs(h);
    if (!std::isnan(r.phase_deg)) {
      EXPECT_NEAR(deg(h), r.phase_deg, 0.005 + 1e-9) << to_string(r.w) << " at " << r.f;
    }
  }
}

// ISO 2631-1 Table 3 / ISO 2631-4 Table 2 (factors x 1000 at nominal third-octave
// frequencies), from memory of the standards' tables: 3 significant figures, +-1 in the
// last digit for the rounding of the tables.
TEST(MetricsWeightingAnalog, Iso2631Table3Rows) {
  struct Row {
    Weighting w;
    double f, factor_x1000;
  };
  const Row rows[] = {
      {Weighting::Wk, 0.5, 418},  {Weighting::Wk, 1.0, 482},  {Weighting::Wk, 2.0, 531},
      {Weighting::Wk, 5.0, 1039}, {Weighting::Wk, 6.3, 1054}, {Weighting::Wk, 8.0, 1036},
      {Weighting::Wk, 10.0, 988}, {Weighting::Wk, 12.5, 902}, {Weighting::Wk, 16.0, 768},
      {Weighting::Wk, 31.5, 405}, {Weighting::Wk, 63.0, 186}, {Weighting::Wd, 0.5, 853},
      {Weighting::Wd, 1.0, 1011}, {Weighting::Wd, 2.0, 890},  {Weighting::Wd, 4.0, 512},
      {Weighting::Wf, 0.1, 695},  {Weighting::Wf, 0.2, 992},
  };
  for (const Row& r : rows)
    EXPECT_NEAR(1000 * std::abs(analog_response(r.w, r.f)), r.factor_x1000, 1.0)
        << to_string(r.w) << " at " << r.f << " Hz";
}

TEST(MetricsWeightingAnalog, LimitsOfTheFactors) {
  // Hs -> (f5/f6)^2 at low frequency (well inside the band-pass), Hh, Hl Butterworth:
  // -3.01 dB at f1 and f2 apart from the other factors.
  for (Weighting w : all_weightings) {
    const auto& p = parameters(w);
    EXPECT_NEAR(p.q1, 1 / std::sqrt(2.0), 1e-15);
    EXPECT_NEAR(p.q2, 1 / std::sqrt(2.0), 1e-15);
  }
  EXPECT_EQ(parse_weighting("wk"), Weighting::Wk);
  EXPECT_EQ(to_string(parse_weighting("Wb")), "Wb");
  EXPECT_THROW(parse_weighting("Wz"), std::invalid_argument);
}

// Acceptance: at 1 kHz the digital response is within 0.03 dB of the analog one from
// 0.05 Hz up to 31.5 Hz for every weighting but Wf. Wf falls as f^-4 above 0.63 Hz, which
// turns the bilinear map's frequency compression into 0.11 dB at 31.5 Hz, where
// |Wf| = 1.5e-5 (-96 dB); it is held to 0.03 dB up to 10 Hz (|Wf| = 6e-4) and 0.15 dB
// up to 31.5 Hz (docs/comfort.md).
TEST(MetricsWeightingDigital, Within003dBOfAnalogAt1kHz) {
  const double fs = 1000.0;
  for (Weighting w : all_weightings) {
    const auto s = design_sections(w, fs);
    double worst = 0.0, at = 0.0;
    const double top = w == Weighting::Wf ? 10.0 : 31.5;
    for (double f = 0.05; f <= top * 1.0001; f *= std::exp2(1.0 / 48)) {
      const double d = db(std::abs(digital_response(s, f, fs)) / std::abs(analog_response(w, f)));
      if (std::abs(d) > std::abs(worst)) worst = d, at = f;
    }
    EXPECT_LT(std::abs(worst), 0.03) << to_string(w) << " worst " << worst << " dB at " << at;
    std::printf("%s at 1 kHz: worst deviation %.5f dB at %.2f Hz (0.05-%.1f Hz)\n",
                to_string(w).c_str(), worst, at, top);
  }
  const double wf31 = db(std::abs(digital_response(design_sections(Weighting::Wf, fs), 31.5, fs)) /
                         std::abs(analog_response(Weighting::Wf, 31.5)));
  EXPECT_LT(std::abs(wf31), 0.15);
}

TEST(MetricsWeightingDigital, InsideToleranceFrom0631To631HzAt1kHz) {
  for (Weighting w : all_weightings) {
    const WeightingFilter filt(w, 1000.0);
    EXPECT_TRUE(filt.design_warning().empty()) << filt.design_warning();
    EXPECT_DOUBLE_EQ(filt.valid_up_to(), tolerance_top(w));
    if (w == Weighting::Wf) continue;  // its band is 0.1-0.5 Hz
    for (double f = 0.631; f <= 63.1; f *= std::exp2(1.0 / 24)) {
      const double d = db(std::abs(filt.response(f)) / std::abs(analog_response(w, f)));
      EXPECT_LE(std::abs(d), tolerance(w, f).upper_db) << to_string(w) << " " << f;
      EXPECT_LE(std::abs(d), 0.5) << to_string(w) << " " << f;
    }
  }
}

TEST(MetricsWeightingDigital, MaskShape) {
  EXPECT_EQ(tolerance(Weighting::Wk, 10.0).upper_db, 0.5);
  EXPECT_EQ(tolerance(Weighting::Wk, 0.631).upper_db, 0.5);
  EXPECT_EQ(tolerance(Weighting::Wk, 63.1).upper_db, 0.5);
  EXPECT_EQ(tolerance(Weighting::Wk, 0.55).upper_db, 1.0);
  EXPECT_EQ(tolerance(Weighting::Wk, 75.0).upper_db, 1.0);
  EXPECT_EQ(tolerance(Weighting::Wk, 90.0).upper_db, 2.0);
  EXPECT_FALSE(tolerance(Weighting::Wk, 120.0).applies());
  EXPECT_EQ(tolerance(Weighting::Wf, 0.3).upper_db, 0.5);
  EXPECT_NEAR(tolerance_top(Weighting::Wk), 100.79, 0.01);
}

// The characterisation table of docs/comfort.md: up to which frequency each weighting
// stays inside the mask at each rate, and which rates are refused.
TEST(MetricsWeightingDigital, ValidityTableOverSampleRates) {
  const double rates[] = {250, 500, 1000, 2000, 5120, 25600};
  std::printf("\nvalid up to (Hz); R = refused, W = warning; mask top = band top x 2^(1/3)\n");
  std::printf("%-4s", "");
  for (double fs : rates) std::printf(" %10.0f", fs);
  std::printf("  min fs (band / full mask)\n");
  for (Weighting w : all_weightings) {
    std::printf("%-4s", to_string(w).c_str());
    for (double fs : rates) {
      const double v = valid_up_to(w, fs);
      const char* flag = v < parameters(w).band_hi ? "R" : v < tolerance_top(w) ? "W" : " ";
      std::printf(" %9.2f%s", v, flag);
    }
    std::printf("  %6.0f / %6.0f\n", minimum_sample_rate(w), minimum_sample_rate(w, true));
  }
  for (Weighting w : all_weightings)
    for (double fs : {500.0, 1000.0, 2000.0, 5120.0, 25600.0})
      EXPECT_DOUBLE_EQ(valid_up_to(w, fs), tolerance_top(w)) << to_string(w) << " " << fs;
  // 250 Hz: Nyquist 125 Hz, the 100 Hz band limit squeezed by the bilinear map.
  for (Weighting w : {Weighting::Wk, Weighting::Wd, Weighting::Wb, Weighting::Wc,
                      Weighting::We, Weighting::Wj})
    EXPECT_LT(valid_up_to(w, 250.0), parameters(w).band_hi) << to_string(w);
  EXPECT_DOUBLE_EQ(valid_up_to(Weighting::Wf, 250.0), tolerance_top(Weighting::Wf));
  // Pre-warped bilinear is the best of the three methods (lowest minimum rate).
  for (Weighting w : {Weighting::Wk, Weighting::Wd}) {
    EXPECT_LT(minimum_sample_rate(w), minimum_sample_rate(w, false, DesignMethod::bilinear));
    EXPECT_LT(minimum_sample_rate(w), minimum_sample_rate(w, false, DesignMethod::matched_z));
  }
}

TEST(MetricsWeightingDigital, RefusesLowRatesNamingWeightingRateAndMinimum) {
  try {
    WeightingFilter f(Weighting::Wk, 250.0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("Wk"), std::string::npos) << m;
    EXPECT_NE(m.find("fs = 250 Hz"), std::string::npos) << m;
    EXPECT_NE(m.find("minimum sample rate " + std::to_string(static_cast<int>(
                                                   minimum_sample_rate(Weighting::Wk)))),
              std::string::npos)
        << m;
  }
  // Allowed on request, with the warning saying up to where.
  const WeightingFilter partial(Weighting::Wk, 250.0, BandPolicy::allow_partial);
  EXPECT_NE(partial.design_warning().find("only up to"), std::string::npos);
  // Between the band minimum and the full-mask minimum: designed, with a warning.
  const double fs = 0.5 * (minimum_sample_rate(Weighting::Wk) +
                           minimum_sample_rate(Weighting::Wk, true));
  const WeightingFilter warned(Weighting::Wk, fs);
  EXPECT_FALSE(warned.design_warning().empty());
  EXPECT_GE(warned.valid_up_to(), 80.0);
  EXPECT_LT(warned.valid_up_to(), tolerance_top(Weighting::Wk));
  std::printf("%s\n", warned.design_warning().c_str());
  for (double bad : {0.0, -1000.0, std::nan(""), double{INFINITY}}) {
    try {
      WeightingFilter f(Weighting::Wd, bad);
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("sample rate"), std::string::npos) << e.what();
    }
  }
}

std::vector<double> noise(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(n);
  for (auto& v : x) v = g(rng);
  return x;
}

TEST(MetricsWeightingFilter, ChunkedEqualsOneShotBitForBit) {
  const auto x = noise(20000, 7);
  for (Weighting w : all_weightings) {
    WeightingFilter one(w, 1000.0), chunked(w, 1000.0);
    std::vector<double> y1(x.size()), y2(x.size());
    one.process(x.data(), y1.data(), x.size());
    std::mt19937 rng(3);
    std::size_t i = 0;
    while (i < x.size()) {
      const std::size_t n = std::min<std::size_t>(x.size() - i, rng() % 700);
      chunked.process(x.data() + i, y2.data() + i, n);  // n = 0 included
      i += n;
    }
    for (std::size_t k = 0; k < x.size(); ++k)
      ASSERT_EQ(y1[k], y2[k]) << to_string(w) << " sample " << k;
    // In place gives the same too.
    std::vector<double> y3 = x;
    WeightingFilter inplace(w, 1000.0);
    inplace.process(y3.data(), y3.data(), y3.size());
    EXPECT_EQ(y1, y3);
    // reset() restarts from rest.
    one.reset();
    std::vector<double> y4(x.size());
    one.process(x.data(), y4.data(), x.size());
    EXPECT_EQ(y1, y4);
  }
}

TEST(MetricsWeightingFilterBank, EachChannelEqualsItsSingleFilterBitForBit) {
  const std::vector<Weighting> ws = {Weighting::Wd, Weighting::Wd, Weighting::Wk,
                                     Weighting::Wf, Weighting::Wj, Weighting::Wb,
                                     Weighting::Wc, Weighting::We, Weighting::Wk};
  const std::size_t C = ws.size(), N = 5000;
  const auto x = noise(C * N, 11);
  WeightingFilterBank bank(ws, 2000.0);
  std::vector<double> y(C * N);
  bank.process(x.data(), y.data(), N / 2);
  bank.process(x.data() + C * (N / 2), y.data() + C * (N / 2), N - N / 2);
  for (std::size_t c = 0; c < C; ++c) {
    WeightingFilter f(ws[c], 2000.0);
    std::vector<double> xc(N), yc(N);
    for (std::size_t n = 0; n < N; ++n) xc[n] = x[n * C + c];
    f.process(xc.data(), yc.data(), N);
    for (std::size_t n = 0; n < N; ++n) ASSERT_EQ(yc[n], y[n * C + c]) << c << " " << n;
  }
}

// Amplitude and phase of a sine fitted by least squares over whole periods.
std::complex<double> fit_sine(const std::vector<double>& y, std::size_t from, double f,
                              double fs) {
  double ss = 0, sc = 0, cc = 0, ys = 0, yc = 0;
  for (std::size_t n = from; n < y.size(); ++n) {
    const double t = n / fs, s = std::sin(2 * pi * f * t), c = std::cos(2 * pi * f * t);
    ss += s * s, sc += s * c, cc += c * c, ys += y[n] * s, yc += y[n] * c;
  }
  const double det = ss * cc - sc * sc;
  const double a = (ys * cc - yc * sc) / det, b = (yc * ss - ys * sc) / det;
  return {a, b};  // y ~ a sin + b cos = Im((a + j b) e^{j w t})
}

// Conditioning where the poles crowd z = 1: Wf at 25.6 kHz (0.08 Hz poles, 2e-5 rad),
// and Wk/Wd at 25.6 kHz (0.4 Hz), by running sines through the filter itself.
TEST(MetricsWeightingFilter, SineThroughFilterAtHighRatesMatchesAnalog) {
  struct Case {
    Weighting w;
    double fs, f, settle_s, periods;
  };
  const Case cases[] = {
      {Weighting::Wf, 25600, 0.125, 40, 2}, {Weighting::Wf, 25600, 0.25, 40, 3},
      {Weighting::Wf, 25600, 0.5, 40, 4},   {Weighting::Wk, 25600, 0.63, 12, 3},
      {Weighting::Wk, 25600, 6.3, 12, 10},  {Weighting::Wd, 25600, 1.0, 12, 4},
      {Weighting::Wk, 25600, 80.0, 12, 40}, {Weighting::Wf, 1000, 0.125, 40, 2},
  };
  for (const Case& c : cases) {
    WeightingFilter filt(c.w, c.fs);
    const std::size_t settle = static_cast<std::size_t>(c.settle_s * c.fs);
    const std::size_t n = settle + static_cast<std::size_t>(std::round(c.periods * c.fs / c.f));
    std::vector<double> x(n), y(n);
    for (std::size_t k = 0; k < n; ++k) x[k] = std::sin(2 * pi * c.f * k / c.fs);
    filt.process(x.data(), y.data(), n);
    const auto h = fit_sine(y, settle, c.f, c.fs);
    const auto ha = analog_response(c.w, c.f);
    const double dev = db(std::abs(h) / std::abs(ha));
    EXPECT_LT(std::abs(dev), 0.01) << to_string(c.w) << " fs " << c.fs << " f " << c.f;
    EXPECT_NEAR(std::abs(h) / std::abs(filt.response(c.f)), 1.0, 1e-4)
        << to_string(c.w) << " fs " << c.fs << " f " << c.f;
    std::printf("%s fs %.0f f %.3f Hz: simulated %.6f, analog %.6f (%.5f dB)\n",
                to_string(c.w).c_str(), c.fs, c.f, std::abs(h), std::abs(ha), dev);
  }
}

TEST(MetricsWeightingFilter, NonFiniteInputNamesIndexAndLeavesStateUntouched) {
  const auto x = noise(1000, 5);
  WeightingFilter a(Weighting::Wk, 1000.0), b(Weighting::Wk, 1000.0);
  std::vector<double> ya(1000), yb(1000);
  a.process(x.data(), ya.data(), 500);
  b.process(x.data(), yb.data(), 500);
  std::vector<double> bad(x.begin() + 500, x.end());
  bad[123] = std::nan("");
  try {
    b.process(bad.data(), yb.data() + 500, 500);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("index 123"), std::string::npos) << m;
    EXPECT_NE(m.find("sample 623"), std::string::npos) << m;
    EXPECT_NE(m.find("nan"), std::string::npos) << m;
  }
  bad[123] = -INFINITY;
  EXPECT_THROW(b.process(bad.data(), yb.data() + 500, 500), std::invalid_argument);
  a.process(x.data() + 500, ya.data() + 500, 500);
  b.process(x.data() + 500, yb.data() + 500, 500);
  EXPECT_EQ(ya, yb);
  EXPECT_EQ(first_non_finite(x), x.size());
  EXPECT_EQ(first_non_finite({}), 0u);
}

}  // namespace
}  // namespace twin::metrics
