// twin-observer's engine without the transport: the reorder window (samples out of order
// within it give the same estimates as in order; older ones are counted late and not
// applied), the live inputs against the offline InputTable, and the engine against the
// filter run directly on the same readings.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "services/observer/live_inputs.hpp"
#include "services/observer/reorder_buffer.hpp"
#include "services/observer/twin_engine.hpp"
#include "ingest/units.hpp"
#include "twin/models/input_table.hpp"
#include "twin/models/model_file.hpp"
#include "twin/observer/config.hpp"
#include "twin/observer/scenario.hpp"

namespace twin::services {
namespace {

TEST(ReorderBuffer, ReleasesInSourceTimeAndCountsLateSamples) {
  ReorderBuffer b(10);  // 10 ns
  std::vector<TimedSample> out;
  EXPECT_TRUE(b.push({100, 1, 1.0}));
  EXPECT_TRUE(b.push({95, 0, 2.0}));  // out of order, within the window
  EXPECT_TRUE(b.push({100, 0, 3.0}));
  b.release(false, out);
  EXPECT_TRUE(out.empty());  // newest 100: nothing at or before 90
  EXPECT_TRUE(b.push({112, 0, 4.0}));
  b.release(false, out);  // horizon 102
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].t_ns, 95);
  EXPECT_EQ(out[1].t_ns, 100);
  EXPECT_EQ(out[1].channel, 0u);  // (time, channel) order, whatever the arrival
  EXPECT_EQ(out[2].channel, 1u);
  EXPECT_FALSE(b.push({100, 2, 5.0}));  // at the released time: late
  EXPECT_FALSE(b.push({50, 2, 5.0}));
  EXPECT_TRUE(b.push({101, 2, 6.0}));   // after it: still in order
  b.release(true, out);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[3].t_ns, 101);
  EXPECT_EQ(out[4].t_ns, 112);
  EXPECT_EQ(b.counts().received, 7);
  EXPECT_EQ(b.counts().late, 2);
  EXPECT_EQ(b.counts().out_of_order, 2);  // 95 (after 100) and 101 (after 112); the late ones are only late
}

std::shared_ptr<const mbs::Model> load(const std::string& rel, const std::vector<std::string>& overrides = {}) {
  return std::make_shared<const mbs::Model>(models::load_model(std::string(TWIN_SOURCE_DIR) + "/" + rel, overrides));
}

// The five-bar with two crank encoders (examples/observers/five_bar_encoders.yaml) over
// 2 s of its benchmark truth, as samples of channels 10 and 11 in ns since the epoch.
struct FiveBarSession {
  observer::ObserverConfig cfg = observer::load_observer_config(std::string(TWIN_SOURCE_DIR) + "/examples/observers/five_bar_encoders.yaml");
  std::shared_ptr<const mbs::Model> model = load("examples/models/five_bar.yaml");
  std::map<std::uint32_t, std::string> channels{{10, cfg.sensors[0].channel}, {11, cfg.sensors[1].channel}, {12, "other"}};
  std::vector<TimedSample> samples;  // in source order
  static constexpr std::int64_t kEpoch = 1'700'000'000'000'000'000LL;
  FiveBarSession() {
    mbs::IntegratorOptions io;
    io.formulation = mbs::Formulation::matrix_r;
    const observer::TruthRun tr = observer::simulate_truth(model, observer::sensor_specs(cfg), io, 0.005, 2.0, 1, 7);
    for (std::size_t i = 0; i < tr.t.size(); ++i)
      for (const auto& r : tr.readings[i])
        samples.push_back({kEpoch + std::llround(tr.t[i] * 1e9), static_cast<std::uint32_t>(10 + r.sensor), r.value});
  }
};

struct EngineRun {
  std::vector<EngineUpdate> updates;
  Eigen::VectorXd q, qd;
  Eigen::MatrixXd P;
  EngineCounts counts;
  ReorderCounts reorder;
};

EngineRun run(const FiveBarSession& s, const std::vector<TimedSample>& arrival, double window_s = 0.05) {
  EngineOptions o;
  o.reorder_window_s = window_s;
  TwinEngine e(s.model, s.cfg, o);
  e.set_channels(s.channels, "five-bar");
  EngineRun r;
  auto keep = [&](const EngineUpdate& u) { r.updates.push_back(u); };
  for (const auto& x : arrival) {
    e.add(x.channel, x.t_ns, x.value);
    e.advance(false, keep);
  }
  e.advance(true, keep);
  r.q = e.filter().estimate().q;
  r.qd = e.filter().estimate().qd;
  r.P = e.filter().covariance();
  r.counts = e.counts();
  r.reorder = e.reorder_counts();
  return r;
}

TEST(TwinEngine, OutOfOrderWithinTheWindowGivesTheSameEstimatesAsInOrder) {
  const FiveBarSession s;
  const EngineRun in_order = run(s, s.samples);
  // Each block of 16 samples (8 steps, 40 ms: inside the 50 ms window) in reverse.
  std::vector<TimedSample> shuffled = s.samples;
  for (std::size_t b = 0; b < shuffled.size(); b += 16) std::reverse(shuffled.begin() + static_cast<long>(b), shuffled.begin() + static_cast<long>(std::min(b + 16, shuffled.size())));
  const EngineRun reordered = run(s, shuffled);
  EXPECT_GT(reordered.reorder.out_of_order, static_cast<long>(s.samples.size() / 2));
  EXPECT_EQ(reordered.reorder.late, 0);
  ASSERT_EQ(in_order.updates.size(), reordered.updates.size());
  EXPECT_EQ(in_order.updates.size(), s.samples.size() / 2);  // one update per step, both encoders
  for (std::size_t i = 0; i < in_order.updates.size(); ++i) {
    ASSERT_EQ(in_order.updates[i].t_ns, reordered.updates[i].t_ns);
    EXPECT_EQ(in_order.updates[i].outcome.innovation, reordered.updates[i].outcome.innovation);
  }
  EXPECT_EQ(in_order.q, reordered.q);
  EXPECT_EQ(in_order.qd, reordered.qd);
  EXPECT_EQ(in_order.P, reordered.P);
  // And the filter itself, run directly on the readings, agrees (the engine adds nothing).
  auto f = observer::make_filter(s.cfg.kind, s.model, observer::sensor_specs(s.cfg), observer::filter_options(s.cfg, *s.model));
  f->initialize(mbs::Data(*s.model), s.cfg.sigma_position, s.cfg.sigma_velocity, s.cfg.sigma_acceleration);
  for (std::size_t i = 0; i < s.samples.size(); i += 2) {
    const double t = 1e-9 * static_cast<double>(s.samples[i].t_ns - s.samples.front().t_ns);
    f->predict_to(t);
    f->correct({{0, t, s.samples[i].value}, {1, t, s.samples[i + 1].value}});
  }
  EXPECT_EQ(f->estimate().q, in_order.q);
}

// The car's by-wire commands on their own topic run behind its sensors: the readings wait
// for the commands of their time, and give the estimates of the commands in order; once
// the commands stop for the silence time the readings go on, the last command held.
TEST(TwinEngine, ReadingsWaitForTheCommandsOfTheirTimeUntilTheCommandsStop) {
  const observer::ObserverConfig cfg = observer::load_observer_config(std::string(TWIN_SOURCE_DIR) + "/examples/observers/bywire_car_imu_wheels.yaml");
  const auto model = load_filter_model(std::string(TWIN_SOURCE_DIR) + "/twin/models/bywire_car.yaml", {}, cfg);
  std::map<std::uint32_t, std::string> channels;
  for (std::size_t k = 0; k < cfg.sensors.size(); ++k) channels[static_cast<std::uint32_t>(k)] = cfg.sensors[k].channel;
  const std::vector<std::string> inputs = observer::input_channels(cfg, *model);
  for (std::size_t i = 0; i < inputs.size(); ++i) channels[static_cast<std::uint32_t>(100 + i)] = inputs[i];
  // 1.2 s of readings at 1 kHz (the model's standing state read without noise: the values
  // do not matter here) and commands at 100 Hz: straight, throttle off.
  constexpr std::int64_t kEpoch = 1'700'000'000'000'000'000LL;
  const auto command = [&](TwinEngine& e, std::int64_t t) {
    for (std::size_t i = 0; i < inputs.size(); ++i) e.add(static_cast<std::uint32_t>(100 + i), t, 0.0);
  };
  const auto readings = [&](TwinEngine& e, std::int64_t t) {
    for (std::size_t k = 0; k < cfg.sensors.size(); ++k) e.add(static_cast<std::uint32_t>(k), t, k == 2 ? 9.81 : 0.0);
  };
  EngineOptions o;  // window 0.05 s, silence 0.5 s
  auto wall = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  o.clock = [&wall] { return wall; };
  TwinEngine e(model, cfg, o);
  e.set_channels(channels, "car");
  std::vector<std::int64_t> updates;
  const auto keep = [&](const EngineUpdate& u) { updates.push_back(u.t_ns); };
  command(e, kEpoch);
  for (std::int64_t ms = 1; ms <= 300; ++ms) readings(e, kEpoch + ms * 1'000'000);
  e.advance(false, keep);
  EXPECT_TRUE(updates.empty()) << "stepped to " << updates.back() - kEpoch << " ns on a command of t = 0";
  for (std::int64_t ms = 10; ms <= 200; ms += 10) command(e, kEpoch + ms * 1'000'000);
  e.advance(false, keep);
  ASSERT_FALSE(updates.empty());
  EXPECT_EQ(updates.back(), kEpoch + 200'000'000);  // up to the newest command, not to 300 - 50 ms
  // The commands stop at 0.2 s; at 0.75 s of readings they have been silent 0.55 s of
  // source time, but only a moment of wall time (a replay at full speed whose commands lag):
  // still waited for. Once none has come for 0.6 s of wall time, held.
  for (std::int64_t ms = 301; ms <= 750; ++ms) readings(e, kEpoch + ms * 1'000'000);
  e.advance(false, keep);
  EXPECT_EQ(updates.back(), kEpoch + 200'000'000);
  wall += std::chrono::milliseconds(600);
  e.advance(false, keep);
  EXPECT_EQ(updates.back(), kEpoch + 700'000'000);  // the window's worth behind the newest reading
}

TEST(TwinEngine, SamplesOlderThanTheWindowAreCountedLateAndNotApplied) {
  const FiveBarSession s;
  // Every 25th reading of crank a arrives 100 ms late (20 steps), beyond the 50 ms window.
  std::vector<TimedSample> arrival;
  std::vector<std::pair<std::int64_t, TimedSample>> held;
  long delayed = 0;
  for (std::size_t i = 0; i < s.samples.size(); ++i) {
    const TimedSample& x = s.samples[i];
    while (!held.empty() && held.front().first <= x.t_ns) {
      arrival.push_back(held.front().second);
      held.erase(held.begin());
    }
    if (x.channel == 10 && (i / 2) % 25 == 7) {
      held.push_back({x.t_ns + 100'000'000, x});
      ++delayed;
    } else {
      arrival.push_back(x);
    }
  }
  for (const auto& h : held) arrival.push_back(h.second);
  const EngineRun r = run(s, arrival);
  EXPECT_EQ(r.reorder.late, delayed);
  EXPECT_EQ(r.counts.applied, static_cast<long>(s.samples.size()) - delayed);
  EXPECT_EQ(r.updates.size(), s.samples.size() / 2);  // the other crank's reading still updates
  // With a window that covers the delay, none is late and every reading is applied.
  const EngineRun wide = run(s, arrival, 0.2);
  EXPECT_EQ(wide.reorder.late, 0);
  EXPECT_EQ(wide.counts.applied, static_cast<long>(s.samples.size()));
  EXPECT_EQ(wide.q, run(s, s.samples).q);
}

TEST(TwinEngine, ASessionWithoutASensorsChannelIsRefusedNamingIt) {
  const FiveBarSession s;
  TwinEngine e(s.model, s.cfg, {});
  try {
    e.set_channels({{0, s.cfg.sensors[0].channel}}, "S");
    FAIL() << "accepted a session without crank b's channel";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("sensor 'crank_b' reads channel 'encoder.theta2', which session S does not have"), std::string::npos)
        << ex.what();
  }
}

// outputs.state_rate: the twin's twin/state rate of the observer file (the car's 100 Hz);
// a bad one is refused naming the field and its line.
TEST(ObserverFile, StateRateIsReadAndABadOneNamesItsLine) {
  const std::string dir = std::string(TWIN_SOURCE_DIR) + "/examples/observers/";
  EXPECT_EQ(observer::load_observer_config(dir + "bywire_car_imu_wheels.yaml").state_rate, 100.0);
  EXPECT_EQ(observer::load_observer_config(dir + "five_bar_encoders.yaml").state_rate, 0.0);  // (every update)
  const std::string file = "format: twin-observer/1\nfilter: {kind: errorekf, dt: 0.005}\n"
                           "sensors:\n  crank_a: {channel: encoder.theta1, kind: encoder, coordinate: theta1, sigma: 0.01}\n";
  EXPECT_EQ(observer::parse_observer_config(file + "outputs: {state_rate: 50}\n", "five.yaml").state_rate, 50.0);
  for (const char* bad : {"outputs: {state_rate: -1}\n", "outputs: {state_rate: .nan}\n", "outputs: {state_rte: 10}\n"}) {
    try {
      observer::parse_observer_config(file + bad, "five.yaml");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::exception& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("five.yaml:5"), std::string::npos) << what;
      EXPECT_NE(what.find("state_r"), std::string::npos) << what;
    }
  }
}

TEST(LiveInputs, LinearAgreesWithTheOfflineTableAndHeldKeepsTheLastSample) {
  auto car = load("twin/models/bywire_car.yaml");
  ASSERT_GE(car->inputs.size(), 2u);
  // Two inputs on their own irregular times (ns from an origin), values in SI.
  const std::int64_t origin = 5'000'000'000LL;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  std::vector<std::pair<std::int64_t, double>> a, b;
  for (int k = 0; k < 40; ++k) a.push_back({origin + 10'000'000LL * k + 3'000'000LL * (k % 3), u(rng)});
  for (int k = 0; k < 25; ++k) b.push_back({origin + 17'000'000LL * k, u(rng)});
  LiveInputs linear(*car, InputHold::linear), held(*car, InputHold::held);
  linear.set_origin(origin);
  held.set_origin(origin);
  // (b in reverse: out of order is put in place.)
  for (const auto& [t, v] : a) linear.add(0, t, v), held.add(0, t, v);
  for (auto it = b.rbegin(); it != b.rend(); ++it) linear.add(1, it->first, it->second), held.add(1, it->first, it->second);
  // The offline table of twinctl estimate: both on the union of their times.
  std::vector<std::int64_t> grid;
  for (const auto& x : a) grid.push_back(x.first);
  for (const auto& x : b) grid.push_back(x.first);
  std::sort(grid.begin(), grid.end());
  grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
  auto interp = [](const std::vector<std::pair<std::int64_t, double>>& s, std::int64_t g) {
    if (g <= s.front().first) return s.front().second;
    if (g >= s.back().first) return s.back().second;
    std::size_t k = 1;
    while (s[k].first < g) ++k;
    const double w = static_cast<double>(g - s[k - 1].first) / static_cast<double>(s[k].first - s[k - 1].first);
    return s[k - 1].second + w * (s[k].second - s[k - 1].second);
  };
  std::vector<double> t;
  std::vector<std::vector<double>> values(car->inputs.size());
  for (std::int64_t g : grid) {
    t.push_back(1e-9 * static_cast<double>(g - origin));
    values[0].push_back(interp(a, g));
    values[1].push_back(interp(b, g));
    for (std::size_t i = 2; i < values.size(); ++i) values[i].push_back(0.0);
  }
  // (The table holds the inputs in their own units: the SI samples less the unit's offset,
  // over its factor, as twinctl estimate converts them.)
  for (int i = 0; i < 2; ++i) {
    const auto unit = ingest::find_unit(car->inputs[static_cast<std::size_t>(i)].unit.empty() ? "1" : car->inputs[static_cast<std::size_t>(i)].unit);
    ASSERT_TRUE(unit.has_value());
    for (double& v : values[static_cast<std::size_t>(i)]) v = (v - unit->offset) / unit->factor;
  }
  const models::InputTable table(t, values, "offline");
  mbs::Data dl(*car), dt(*car), dh(*car);
  for (int k = -5; k < 500; ++k) {
    const double tk = 0.001 * k + 0.0004;
    linear.evaluate(tk, dl);
    table.evaluate(tk, dt);
    held.evaluate(tk, dh);
    for (int i = 0; i < 2; ++i) {
      const Eigen::Index e = i;
      EXPECT_NEAR(dl.input_value[e], dt.input_value[e], 1e-12 * std::max(1.0, std::abs(dt.input_value[e]))) << "t " << tk;
      EXPECT_NEAR(dl.input_rate[e], dt.input_rate[e], 1e-9 * std::max(1.0, std::abs(dt.input_rate[e]))) << "t " << tk;
      // Held: the last sample at or before t.
      const auto& smp = i == 0 ? a : b;
      const auto unit = ingest::find_unit(car->inputs[static_cast<std::size_t>(i)].unit.empty() ? "1" : car->inputs[static_cast<std::size_t>(i)].unit);
      double last = smp.front().second;
      for (const auto& x : smp)
        if (1e-9 * static_cast<double>(x.first - origin) <= tk) last = x.second;
      EXPECT_DOUBLE_EQ(dh.input_value[e], (last - unit->offset) / unit->factor) << "t " << tk;
      EXPECT_EQ(dh.input_rate[e], 0.0);
    }
  }
  EXPECT_THROW(parse_input_hold("cubic"), std::invalid_argument);
}

}  // namespace
}  // namespace twin::services
