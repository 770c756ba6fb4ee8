// Decimation before weighting in ComfortChannel (services/monitor/channel_metrics.hpp):
// the policy, chunk-exactness, and agreement of the decimated and full-rate metrics on a
// band-limited signal to the in-band tolerance of the weighting mask (+-0.5 dB, the
// ISO 8041-style contract of twin/metrics/weighting.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "services/monitor/channel_metrics.hpp"

using namespace twin::monitor;
namespace m = twin::metrics;

namespace {

ComfortSetup seat_setup(const std::string& axis, bool decimate) {
  ChannelMeta meta;
  meta.name = "seat.acc." + axis;
  meta.quantity = "acceleration";
  meta.unit = "m/s^2";
  meta.body = "cabin";
  meta.location = "seat";
  meta.axis = axis;
  auto s = choose_comfort_setup(meta, {});
  s.decimate = decimate;
  return s;
}

// Band-limited: sines from 0.8 to 63 Hz with seeded amplitudes and phases, plus gravity.
std::vector<double> band_limited(std::size_t n, double fs, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double f[] = {0.8, 1.6, 3.15, 5.0, 8.0, 12.5, 20.0, 31.5, 50.0, 63.0};
  double a[10], ph[10];
  for (int k = 0; k < 10; ++k) a[k] = 0.1 + 0.4 * u(rng), ph[k] = 2 * std::numbers::pi * u(rng);
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    double v = 9.80665;
    for (int k = 0; k < 10; ++k) v += a[k] * std::sin(2 * std::numbers::pi * f[k] * t + ph[k]);
    x[i] = v;
  }
  return x;
}

double db(double a, double b) { return 20 * std::log10(a / b); }

}  // namespace

TEST(MonitorDecimation, Policy) {
  EXPECT_EQ(decimation_factor(25600), 16u);
  EXPECT_EQ(decimation_factor(51200), 32u);
  EXPECT_EQ(decimation_factor(5120), 4u);
  EXPECT_EQ(decimation_factor(4096), 4u);
  EXPECT_EQ(decimation_factor(4095), 2u);
  EXPECT_EQ(decimation_factor(2048), 2u);
  EXPECT_EQ(decimation_factor(2047), 1u);
  EXPECT_EQ(decimation_factor(1000), 1u);
  ComfortChannel on(seat_setup("z", true), 25600), off(seat_setup("z", false), 25600);
  EXPECT_EQ(on.decimation(), 16u);
  EXPECT_DOUBLE_EQ(on.output_rate(), 1600.0);
  EXPECT_DOUBLE_EQ(on.filter().sample_rate(), 1600.0);
  EXPECT_EQ(off.decimation(), 1u);
  EXPECT_DOUBLE_EQ(off.output_rate(), 25600.0);
  ComfortChannel low(seat_setup("z", true), 2000);
  EXPECT_EQ(low.decimation(), 1u);
}

TEST(MonitorDecimation, ChunkExact) {
  const double fs = 25600;
  const auto x = band_limited(3 * 25600 + 123, fs, 3);
  ComfortChannel one(seat_setup("z", true), fs), a(seat_setup("z", true), fs), b(seat_setup("z", true), fs);
  one.add(x);
  for (std::size_t i = 0; i < x.size(); i += 512) a.add(std::span<const double>(x).subspan(i, std::min<std::size_t>(512, x.size() - i)));
  for (std::size_t i = 0; i < x.size(); i += 4093) b.add(std::span<const double>(x).subspan(i, std::min<std::size_t>(4093, x.size() - i)));
  for (const auto* c : {&a, &b}) {
    EXPECT_EQ(c->metrics().aw, one.metrics().aw);
    EXPECT_EQ(c->metrics().vdv, one.metrics().vdv);
    EXPECT_EQ(c->metrics().mtvv, one.metrics().mtvv);
    EXPECT_EQ(c->metrics().peak, one.metrics().peak);
    EXPECT_EQ(c->samples(), one.samples());
  }
}

// Decimated and full-rate agree to the in-band tolerance (+-0.5 dB); measured: far inside.
TEST(MonitorDecimation, AgreesWithFullRateOnBandLimitedSignal) {
  const double fs = 25600;
  const auto x = band_limited(20 * 25600, fs, 1);
  for (const char* axis : {"x", "z"}) {
    ComfortChannel dec(seat_setup(axis, true), fs), full(seat_setup(axis, false), fs);
    dec.add(x);
    full.add(x);
    const auto d = dec.metrics(), f = full.metrics();
    std::printf("axis %s (%s): a_w %.6g / %.6g (%+.4f %%), VDV %.6g / %.6g (%+.4f %%), MTVV %.6g / %.6g (%+.4f %%), "
                "crest %.5g / %.5g (%+.4f %%)\n",
                axis, m::to_string(dec.setup().weighting).c_str(), d.aw, f.aw, 100 * (d.aw / f.aw - 1), d.vdv, f.vdv,
                100 * (d.vdv / f.vdv - 1), d.mtvv, f.mtvv, 100 * (d.mtvv / f.mtvv - 1), d.crest_factor,
                f.crest_factor, 100 * (d.crest_factor / f.crest_factor - 1));
    EXPECT_LT(std::abs(db(d.aw, f.aw)), 0.5);
    EXPECT_LT(std::abs(db(d.vdv, f.vdv)), 0.5);
    EXPECT_LT(std::abs(db(d.mtvv, f.mtvv)), 0.5);
    // The contract is the mask; the decimator is far better than that (60 dB, +-0.02 dB):
    EXPECT_NEAR(d.aw / f.aw, 1.0, 2e-3);
    // Peak: sampled at 1.6 kHz, at most 1 - cos(pi 63 / 1600) = 0.77 % low for the top sine
    // (plus the weighting's own difference); never meaningfully high.
    EXPECT_LT(d.peak / f.peak, 1.0 + 1e-3);
    EXPECT_GT(d.peak / f.peak, 1.0 - 8e-3);
  }
}
