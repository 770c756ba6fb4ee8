// Spectra: Parseval for the Welch PSD, the amplitude of a sine, the level of seeded white
// noise, the segment length from the resolution, the band comparison, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "twin/metrics/spectrum.hpp"

#include "test_support.hpp"

namespace twin::metrics {
namespace {

using twin::test::expect_refusal;

constexpr double pi = std::numbers::pi;


std::vector<double> white_noise(std::size_t n, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> d(0.0, sigma);
  std::vector<double> v(n);
  for (double& x : v) x = d(rng);
  return v;
}

double integral(const Spectrum& s) {
  double sum = 0.0;
  for (double v : s.value) sum += v;
  return sum * s.resolution;
}

double variance(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return s / static_cast<double>(v.size());
}

TEST(metrics_spectrum, SegmentLengthFromResolution) {
  EXPECT_EQ(welch_segment_length(1000.0, 1.0), 1024u);
  EXPECT_EQ(welch_segment_length(1024.0, 1.0), 1024u);
  EXPECT_EQ(welch_segment_length(1024.0, 0.9), 2048u);
  EXPECT_EQ(welch_segment_length(25600.0, 0.5), 65536u);
  const auto x = white_noise(10000, 1.0, 1);
  const Spectrum s = welch_psd(x, 1000.0, {.resolution = 1.0});
  EXPECT_EQ(s.segment_length, 1024u);
  EXPECT_EQ(s.segments, 1 + (10000u - 1024u) / 512u);
  EXPECT_EQ(s.samples_used, (s.segments - 1) * 512u + 1024u);
  EXPECT_NEAR(s.resolution, 1000.0 / 1024.0, 1e-15);
  ASSERT_EQ(s.frequency.size(), 513u);
  EXPECT_DOUBLE_EQ(s.frequency.back(), 500.0);
}

TEST(metrics_spectrum, ParsevalIsExactForRectangularSegmentsWithoutOverlap) {
  // 8 whole segments, no detrending: the integral is the mean square of the record.
  auto x = white_noise(8 * 256, 2.0, 7);
  for (double& v : x) v += 0.3;
  const Spectrum s = welch_psd(
      x, 200.0, {.resolution = 1.0, .window = Window::rectangular, .overlap = 0.0, .remove_mean = false});
  ASSERT_EQ(s.segment_length, 256u);
  ASSERT_EQ(s.segments, 8u);
  double ms = 0.0;
  for (double v : x) ms += v * v;
  ms /= static_cast<double>(x.size());
  EXPECT_NEAR(integral(s), ms, 1e-12 * ms);
}

TEST(metrics_spectrum, ParsevalWithHannAndOverlapGivesTheVariance) {
  const auto x = white_noise(1 << 17, 1.5, 11);
  const Spectrum s = welch_psd(x, 500.0, {.resolution = 1.0});
  EXPECT_NEAR(integral(s) / variance(x), 1.0, 0.01);
  // A sine with an offset: the variance is A^2 / 2, the offset is removed.
  std::vector<double> y(1 << 16);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = 5.0 + 2.0 * std::sin(2.0 * pi * 37.3 * static_cast<double>(i) / 500.0);
  const Spectrum t = welch_psd(y, 500.0, {.resolution = 0.5});
  EXPECT_NEAR(integral(t), 2.0, 0.01);
}

TEST(metrics_spectrum, WhiteNoiseLevelIsTwoSigmaSquaredOverFs) {
  const double fs = 1000.0, sigma = 0.5;
  const auto x = white_noise(1 << 18, sigma, 2024);
  const Spectrum s = welch_psd(x, fs, {.resolution = 2.0});
  double mean = 0.0;
  for (std::size_t k = 1; k + 1 < s.value.size(); ++k) mean += s.value[k];
  mean /= static_cast<double>(s.value.size() - 2);
  EXPECT_NEAR(mean / (2.0 * sigma * sigma / fs), 1.0, 0.01);
}

TEST(metrics_spectrum, SineAmplitudeOnItsBin) {
  // 4096 samples at 1024 Hz: bins every 0.25 Hz; 50 Hz is bin 200.
  const double fs = 1024.0, a = 3.0;
  std::vector<double> x(4096);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 0.7 + a * std::sin(2.0 * pi * 50.0 * static_cast<double>(i) / fs + 0.4);
  for (Window w : {Window::hann, Window::rectangular}) {
    const Spectrum s = amplitude_spectrum(x, fs, w);
    ASSERT_EQ(s.segment_length, 4096u);
    EXPECT_DOUBLE_EQ(s.frequency[200], 50.0);
    EXPECT_NEAR(s.value[200], a, 1e-9);
    EXPECT_NEAR(s.value[0], 0.7, 1e-9);  // the mean
    EXPECT_LT(s.value[300], 1e-9);
  }
  // A prime length is cut to the largest 2^a 3^b 5^c below it.
  std::vector<double> y(10007, 1.0);
  const Spectrum p = amplitude_spectrum(y, 100.0);
  EXPECT_EQ(p.segment_length, 10000u);
  EXPECT_NEAR(p.value[0], 1.0, 1e-12);
}

TEST(metrics_spectrum, BandComparison) {
  const double fs = 400.0;
  const auto a = white_noise(1 << 16, 1.0, 3);
  auto b = a;
  for (double& v : b) v *= 2.0;
  const Spectrum pa = welch_psd(a, fs, {.resolution = 1.0});
  const Spectrum pb = welch_psd(b, fs, {.resolution = 1.0});
  const BandComparison c = compare_spectra(pa, pb, 10.0, 50.0);
  EXPECT_NEAR(c.rms_ratio, 2.0, 1e-12);
  EXPECT_NEAR(c.log_spectral_distance, 20.0 * std::log10(2.0), 1e-9);  // 6.02 dB everywhere
  EXPECT_EQ(c.bins, 52u);  // f_k = 0.78125 k, k = 13..64
  // White noise of unit variance at 400 Hz: the band [10, 50] Hz holds 40/200 of it.
  EXPECT_NEAR(c.rms_reference, std::sqrt(40.0 / 200.0), 0.02);
  EXPECT_NEAR(band_rms(pa, 0.0, 200.0), 1.0, 0.02);
  const Spectrum coarse = welch_psd(a, fs, {.resolution = 4.0});
  expect_refusal([&] { compare_spectra(pa, coarse, 10.0, 50.0); }, {"different bins"});
  expect_refusal([&] { compare_spectra(pa, pb, 300.0, 350.0); }, {"holds no bin"});
  const Spectrum amp = amplitude_spectrum(a, fs);
  expect_refusal([&] { band_rms(amp, 1.0, 2.0); }, {"PSD"});
}

TEST(metrics_spectrum, RefusesBadInput) {
  auto x = white_noise(2048, 1.0, 5);
  expect_refusal([&] { welch_psd(x, 1000.0, {.resolution = 0.1}); }, {"16384 samples", "2048"});
  expect_refusal([&] { welch_psd(x, 0.0); }, {"sample rate"});
  expect_refusal([&] { welch_psd(x, 1000.0, {.resolution = -1.0}); }, {"resolution"});
  x[1500] = std::numeric_limits<double>::quiet_NaN();
  expect_refusal([&] { welch_psd(x, 1000.0, {.resolution = 2.0}); }, {"x[1500]", "NaN"});
  expect_refusal([&] { amplitude_spectrum(x, 1000.0); }, {"x[1500]"});
  const std::vector<double> one{1.0};
  expect_refusal([&] { amplitude_spectrum(one, 1000.0); }, {"at least 2"});
}

}  // namespace
}  // namespace twin::metrics
