// twin-monitor's engine without DDS: live (batched) metrics equal the offline path, bad
// samples are counted and skipped, low rates refused, ticks on source time, pairs.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "ingest/diagnostics.hpp"
#include "services/monitor/channel_metrics.hpp"
#include "services/monitor/engine.hpp"
#include "services/monitor/monitor_config.hpp"

using namespace twin::monitor;
namespace m = twin::metrics;

namespace {

constexpr std::int64_t kStart = 1'700'000'000'000'000'000;

CatalogChannel channel(std::uint32_t id, std::string name, std::string location, std::string axis, double rate) {
  CatalogChannel c;
  c.id = id;
  c.name = std::move(name);
  c.quantity = "acceleration";
  c.unit = "m/s^2";
  c.source_unit = "m/s^2";
  c.body = "chassis";
  c.location = std::move(location);
  c.axis = std::move(axis);
  c.rate_hz = rate;
  c.provenance = "test";
  return c;
}

std::vector<double> signal(std::size_t n, double fs, double f, double amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = amp * std::sin(2 * std::numbers::pi * f * i / fs) + noise(rng);
  return x;
}

// Feeds x as uniform batches of `batch` samples.
void feed(MonitorEngine& e, std::uint32_t ch, const std::vector<double>& x, double fs, std::size_t batch,
          std::uint64_t& seq, std::int64_t skip_from = -1, std::size_t skip = 0) {
  const std::int64_t period_ps = std::llround(1e12 / fs);
  for (std::size_t i = 0; i < x.size(); i += batch) {
    const std::size_t n = std::min(batch, x.size() - i);
    BatchView b;
    b.vehicle_id = "car";
    b.session_id = "s1";
    b.sequence = ++seq;
    b.channel = ch;
    b.first_index = i;
    std::size_t offset = (skip_from >= 0 && i >= static_cast<std::size_t>(skip_from)) ? skip : 0;
    b.first_time_ns = kStart + (static_cast<std::int64_t>(i + offset) * period_ps + 500) / 1000;
    b.period_ps = period_ps;
    b.values = std::span<const double>(x.data() + i, n);
    e.on_batch(b);
  }
}

SessionCatalog catalog(std::vector<CatalogChannel> channels) {
  SessionCatalog c;
  c.vehicle_id = "car";
  c.session_id = "s1";
  c.start_ns = kStart;
  c.channels = std::move(channels);
  return c;
}

}  // namespace

TEST(MonitorSetup, WeightingFromLocationAndAxis) {
  auto seat_x = choose_comfort_setup(channel(0, "a", "seat", "x", 1000), {});
  EXPECT_EQ(seat_x.weighting, m::Weighting::Wd);
  EXPECT_EQ(seat_x.k, 1.0);
  auto feet_z = choose_comfort_setup(channel(0, "a", "feet", "z", 1000), {});
  EXPECT_EQ(feet_z.weighting, m::Weighting::Wk);
  EXPECT_DOUBLE_EQ(feet_z.k, 0.4);
  auto back_x = choose_comfort_setup(channel(0, "a", "backrest", "x", 1000), {});
  EXPECT_EQ(back_x.weighting, m::Weighting::Wc);
  EXPECT_DOUBLE_EQ(back_x.k, 0.8);
  auto health = choose_comfort_setup(channel(0, "a", "seat", "y", 1000), {.assessment = "health"});
  EXPECT_DOUBLE_EQ(health.k, 1.4);
  auto unknown = choose_comfort_setup(channel(0, "a", "handlebar", "z", 1000), {});
  EXPECT_EQ(unknown.weighting, m::Weighting::Wk);
  auto gyro = channel(0, "g", "imu", "z", 1000);
  gyro.quantity = "angular_velocity";
  gyro.unit = "rad/s";
  EXPECT_THROW(choose_comfort_setup(gyro, {}), std::invalid_argument);
  EXPECT_THROW(choose_comfort_setup(channel(0, "a", "seat", "", 1000), {}), std::invalid_argument);
}

TEST(MonitorEngine, LiveEqualsOfflineAndNanIsSkipped) {
  const double fs = 2000;
  auto x = signal(7000, fs, 4.0, 1.0, 1);
  MonitorEngine e({}, nullptr);
  e.on_catalog(catalog({channel(0, "seat.z", "seat", "z", fs)}));
  std::vector<double> with_nan = x;
  with_nan[1234] = std::nan("");
  std::uint64_t seq = 0;
  feed(e, 0, with_nan, fs, 40, seq);
  // Running reports at 1, 2, 3 s of source time.
  auto running = e.take_comfort();
  ASSERT_EQ(running.size(), 3u);
  EXPECT_FALSE(running.back().final_summary);
  e.finish("car", "test");
  auto final = e.take_comfort();
  ASSERT_EQ(final.size(), 1u);
  EXPECT_TRUE(final[0].final_summary);
  EXPECT_EQ(final[0].nan_skipped, 1u);

  std::vector<double> finite = x;
  finite.erase(finite.begin() + 1234);
  ComfortChannel offline(choose_comfort_setup(channel(0, "seat.z", "seat", "z", fs), {}), fs);
  offline.add(finite);
  const auto a = final[0].metrics, b = offline.metrics();
  EXPECT_EQ(a.aw, b.aw);
  EXPECT_EQ(a.vdv, b.vdv);
  EXPECT_EQ(a.mtvv, b.mtvv);
  EXPECT_EQ(a.crest_factor, b.crest_factor);
  EXPECT_EQ(a.samples, 6999);
  const auto summaries = e.take_summaries();
  ASSERT_EQ(summaries.size(), 1u);
  EXPECT_EQ(summaries[0]["channels"]["seat.z"]["nan_skipped"], 1);
  EXPECT_EQ(summaries[0]["channels"]["seat.z"]["comfort"]["a_w"].get<double>(), b.aw);
}

TEST(MonitorEngine, LowRateRefusedGapsCounted) {
  MonitorEngine e({}, nullptr);
  e.on_catalog(catalog({channel(0, "imu.z", "imu", "z", 100), channel(1, "seat.z", "seat", "z", 1000)}));
  std::uint64_t seq = 0;
  feed(e, 0, signal(300, 100, 2, 1, 2), 100, 10, seq);
  feed(e, 1, signal(3000, 1000, 2, 1, 3), 1000, 100, seq, /*skip_from=*/1500, /*skip=*/50);
  const auto c = e.counters();
  ASSERT_EQ(c.refused.size(), 1u);
  EXPECT_NE(c.refused[0].find("imu.z"), std::string::npos);
  EXPECT_NE(c.refused[0].find("Wk"), std::string::npos);
  EXPECT_EQ(c.refused_samples, 300u);
  EXPECT_EQ(c.gaps, 1u);
  EXPECT_EQ(c.gap_samples, 50u);
  e.finish("", "test");
  const auto s = e.take_summaries().at(0);
  EXPECT_TRUE(s["channels"]["imu.z"].contains("refused"));
  EXPECT_EQ(s["channels"]["seat.z"]["gaps"], 1);
}

TEST(MonitorEngine, VectorSumAndPairs) {
  const double fs = 1000;
  MonitorEngine e(MonitorConfig::parse("version: 1\npairs:\n  - {measured: seat.z, model: model.z}\n"
                                       "  - {measured: seat.x, model: 'state:ax'}\n",
                                       "cfg.yaml"),
                  nullptr);
  auto model = channel(3, "model.z", "model", "", fs);
  e.on_catalog(catalog({channel(0, "seat.x", "seat", "x", fs), channel(1, "seat.y", "seat", "y", fs),
                        channel(2, "seat.z", "seat", "z", fs), model}));
  std::uint64_t seq = 0;
  const auto x = signal(2500, fs, 3, 0.5, 4), y = signal(2500, fs, 5, 0.3, 5), z = signal(2500, fs, 7, 1.0, 6);
  std::vector<double> z_model(z);
  for (double& v : z_model) v *= 1.1;
  feed(e, 0, x, fs, 50, seq);
  feed(e, 1, y, fs, 50, seq);
  feed(e, 2, z, fs, 50, seq);
  feed(e, 3, z_model, fs, 50, seq);
  // The state: seat.x exactly, every 2nd sample.
  for (std::size_t i = 0; i < x.size(); i += 2) {
    StateView st;
    st.vehicle_id = "car";
    st.session_id = "s1";
    st.time_ns = kStart + static_cast<std::int64_t>(i) * 1'000'000;
    const double v = x[i];
    st.lookup = [v](const std::string& n) -> std::optional<std::pair<double, std::string>> {
      if (n == "ax") return std::make_pair(v, std::string("m/s^2"));
      return std::nullopt;
    };
    e.on_state(st);
  }
  e.take_comfort();
  e.take_validation();
  e.finish("car", "test");
  const auto finals = e.take_comfort();
  ASSERT_EQ(finals.size(), 3u);  // model.z has no axis: refused
  double aw[3] = {0, 0, 0};
  for (const auto& r : finals) {
    if (r.channel == "seat.x") aw[0] = r.metrics.aw;
    if (r.channel == "seat.y") aw[1] = r.metrics.aw;
    if (r.channel == "seat.z") aw[2] = r.metrics.aw;
  }
  for (const auto& r : finals) {
    if (r.channel.rfind("seat.", 0) == 0) {
      EXPECT_NEAR(r.vector_sum, std::sqrt(aw[0] * aw[0] + aw[1] * aw[1] + aw[2] * aw[2]), 1e-12);
    }
  }
  const auto v = e.take_validation();
  ASSERT_EQ(v.size(), 2u);
  EXPECT_NEAR(v[0].metrics.sg_magnitude, 0.1, 1e-12);
  EXPECT_NEAR(v[0].metrics.sg_phase, 0.0, 1e-6);
  EXPECT_EQ(v[0].metrics.samples, 2500u);
  // Interpolating every 2nd sample of a noisy signal: close, not equal.
  EXPECT_GT(v[1].metrics.pearson_r, 0.5);
  EXPECT_EQ(v[1].metrics.samples, 2500u);  // the last measured sample, 1 ms past the last state: within one model step, held
}

TEST(MonitorConfig, ErrorsNameLineAndKey) {
  try {
    MonitorConfig::parse("version: 1\nchannels:\n  - name: a\n    weighting: Wq\n", "m.yaml");
    FAIL();
  } catch (const twin::ingest::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.yaml:4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("weighting"), std::string::npos) << e.what();
  }
  try {
    MonitorConfig::parse("version: 1\ncolour: red\n", "m.yaml");
    FAIL();
  } catch (const twin::ingest::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.yaml:2"), std::string::npos) << e.what();
  }
  const auto c = MonitorConfig::parse(
      "version: 1\ntau_s: 1\nchannels:\n  - {name: a, location: feet, lowpass_hz: 250}\n  - {name: b, ignore: true}\n",
      "m.yaml");
  ASSERT_EQ(c.channels.size(), 2u);
  EXPECT_EQ(*c.channels[0].comfort.lowpass_hz, 250);
  EXPECT_TRUE(c.channels[1].ignore);
}

TEST(MonitorPairs, UnitMismatchRefused) {
  auto a = channel(0, "a", "", "z", 100);
  auto b = channel(1, "b", "", "z", 100);
  b.source_unit = "g";
  EXPECT_NE(unit_mismatch(a, b, false), "");
  EXPECT_EQ(unit_mismatch(a, b, true), "");
  b.unit = "rad/s";
  EXPECT_NE(unit_mismatch(a, b, true), "");
}

TEST(MonitorConfig, ShippedExampleLoads) {
  const auto c = MonitorConfig::load(std::string(TWIN_SOURCE_DIR) + "/examples/monitor/monitor.yaml");
  EXPECT_EQ(c.channels.size(), 3u);
  ASSERT_EQ(c.pairs.size(), 1u);
  EXPECT_EQ(c.pairs[0].model, "state:footrest.acc.z");
}
