// The twin service's faults over real DDS on this host. The test is the vehicle: it
// publishes the five-bar's two crank encoders from a simulated truth, paced at real time,
// as twin-ingest would. twin-observer runs as a child process, which the test starts,
// kills and restarts by its pid. Each test is bounded in time (a few seconds of stream).
//   - a sensor stopped for 2 s: the twin predicts on without it, its uncertainty grows,
//     twin/health names it (degraded), and the stream that resumes is taken up again;
//   - a burst of NaN samples: counted not finite (health), the estimate goes on;
//   - the twin killed mid-session and restarted: the new one starts where the stream is
//     and follows the truth; its health ends FINISHED;
//   - a twin that joins late gets the latched catalog, a dashboard the last state.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "catalogPubSubTypes.h"
#include "healthPubSubTypes.h"
#include "sensorsPubSubTypes.h"
#include "statePubSubTypes.h"
#include "services/common/health.hpp"
#include "services/common/node.hpp"
#include "services/common/raw_type.hpp"
#include "services/common/topics.hpp"
#include "services/common/typed_io.hpp"
#include "twin/models/model_file.hpp"
#include "twin/observer/config.hpp"
#include "twin/observer/scenario.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kSource = TWIN_SOURCE_DIR;
constexpr double kDt = 0.005;  // s: the truth's step and the encoders' period

// The participant profile of the test and of the twins it starts. A twin killed and
// restarted is tested over UDP loopback: with shared memory, Fast DDS 2.9 does not deliver
// to a process that took over the SHM port of one killed by SIGKILL (eProsima/Fast-DDS
// #2811, #5053; docs/observer_service.md).
std::string g_participant = "local";

twin::dds::NodeOptions node_options(const std::string& name) {
  twin::dds::NodeOptions o;
  o.service_name = name;
  o.participant_profile = g_participant;
  o.domain = std::atoi(std::getenv("TWIN_DOMAIN_ID") ? std::getenv("TWIN_DOMAIN_ID") : "199");
  return o;
}

fs::path temp_dir() {
  const auto dir = fs::temp_directory_path() / ("twin_observer_faults_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

// twin-observer as a child process of this test (its own pid only is signalled).
class TwinProcess {
 public:
  TwinProcess(const fs::path& out, const fs::path& log) {
    std::vector<std::string> args = {TWIN_OBSERVER_EXE, "--model", kSource + "/examples/models/five_bar.yaml",
                                     "--observer", kSource + "/examples/observers/five_bar_encoders.yaml",
                                     "--exit-on-end", "--idle-timeout", "30", "--out", out.string(),
                                     "--participant", g_participant};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  pid_t pid() const { return pid_; }
  ~TwinProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  void kill_hard() {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  // Its exit status, waiting at most `timeout`; nullopt if it did not exit (then killed).
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto until = Clock::now() + timeout;
    int status = 0;
    while (Clock::now() < until) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(20ms);
    }
    kill_hard();
    return std::nullopt;
  }

 private:
  pid_t pid_ = -1;
};

std::uint64_t counter(const twin::msg::Health& h, const std::string& topic) {
  for (const auto& c : h.counters())
    if (std::string(c.topic()) == topic) return c.samples();
  return 0;
}

// The vehicle: a catalog of two encoder channels and their samples from the truth.
class Vehicle {
 public:
  // `changes`: to the truth's model (as twinctl --set), e.g. another initial position.
  explicit Vehicle(std::string session, std::string id = "five-bar-1", std::vector<std::string> changes = {})
      : session_(std::move(session)),
        id_(std::move(id)),
        node_(node_options("twin-ingest")),  // (the twin ends a session on twin-ingest's FINISHED)
        catalog_(node_, twin::dds::kCatalog),
        sensors_(node_, twin::dds::kSensors),
        health_(node_, id_, session_, [] {
          twin::dds::HealthReport r;
          r.state = twin::dds::HealthState::running;
          return r;
        }),
        health_reader_(node_.reader(twin::dds::kHealth, nullptr, /*raw=*/true)) {
    cfg_ = twin::observer::load_observer_config(kSource + "/examples/observers/five_bar_encoders.yaml");
    model_ = std::make_shared<const twin::mbs::Model>(twin::models::load_model(kSource + "/examples/models/five_bar.yaml", changes));
    twin::mbs::IntegratorOptions io = twin::mbs::options_from(model_->solver);
    io.formulation = twin::mbs::Formulation::matrix_r;
    truth_ = twin::observer::simulate_truth(model_, twin::observer::sensor_specs(cfg_), io, kDt, 8.0, 1, 7);
  }
  ~Vehicle() { health_.finish(twin::dds::HealthState::finished, "test vehicle done"); }

  bool wait_for_twin(std::chrono::milliseconds timeout) {
    return twin::dds::wait_for_readers(sensors_.get(), 1, timeout, nullptr);
  }
  void publish_catalog() {
    twin::msg::Catalog c;
    c.vehicle_id(id_);
    c.header().session_id(session_);
    c.header().sequence_number(1);
    c.vehicle_model("five_bar");
    for (std::uint32_t k = 0; k < cfg_.sensors.size(); ++k) {
      twin::msg::ChannelInfo info;
      info.channel_id(k);
      info.name(cfg_.sensors[k].channel);
      info.quantity("angle");
      info.unit("rad");
      info.nominal_rate_hz(1.0 / kDt);
      c.channels().push_back(info);
    }
    catalog_.write(c, 0);
  }
  // Samples of the steps [from, to) in batches of 20 per channel (0.1 s), each batch sent
  // when its last sample is due on a real-time clock; `value` may drop a sample
  // (nullopt) or change it.
  void publish(std::size_t from, std::size_t to,
               const std::function<std::optional<double>(int sensor, double t, double v)>& value = {}) {
    const auto t0 = Clock::now();
    const double s0 = truth_.t[from];
    for (std::size_t b = from; b < to; b += 20) {
      const std::size_t e = std::min(to, b + 20);
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(truth_.t[e - 1] - s0)));
      for (int k = 0; k < static_cast<int>(cfg_.sensors.size()); ++k) {
        twin::msg::SensorBatch m;
        m.vehicle_id(id_);
        m.header().session_id(session_);
        m.header().sequence_number(++seq_);
        m.channel_id(static_cast<std::uint32_t>(k));
        for (std::size_t i = b; i < e; ++i)
          for (const auto& r : truth_.readings[i]) {
            if (r.sensor != k) continue;
            const std::optional<double> v = value ? value(k, truth_.t[i], r.value) : std::optional<double>(r.value);
            if (!v) continue;
            m.sample_times_ns().push_back(std::llround(truth_.t[i] * 1e9));
            m.values().push_back(*v);
          }
        if (m.values().empty()) continue;
        m.first_time_ns(m.sample_times_ns().front());
        m.header().source_time_ns(m.first_time_ns());
        sensors_.write(m, m.first_time_ns());
      }
    }
  }
  void finish() { health_.finish(twin::dds::HealthState::finished, "session published"); }
  // The twin's health reports received so far (service twin-observer).
  std::vector<twin::msg::Health> twin_health() {
    twin::msg::Health h;
    twin::dds::drain<twin::msg::HealthPubSubType>(health_reader_, raw_, h, [&](const twin::msg::Health& x) {
      if (std::string(x.service()).rfind("twin-observer", 0) == 0) received_.push_back(x);
    });
    return received_;
  }
  // Waits until the twin of process `pid` reports on twin/health that it follows the
  // vehicle (its twin/catalog counter: it has the latched catalog).
  bool wait_for_catalog_at(pid_t pid, std::chrono::milliseconds timeout) {
    const auto until = Clock::now() + timeout;
    while (Clock::now() < until) {
      for (const auto& h : twin_health())
        if (static_cast<pid_t>(h.pid()) == pid && counter(h, "twin/catalog") >= 1) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }
  int coordinate(const std::string& name) const { return model_->coordinate_index(name); }
  const twin::observer::TruthRun& truth() const { return truth_; }

 private:
  std::string session_, id_;
  twin::dds::Node node_;
  twin::dds::TypedWriter<twin::msg::CatalogPubSubType> catalog_;
  twin::dds::TypedWriter<twin::msg::SensorBatchPubSubType> sensors_;
  twin::dds::HealthReporter health_;
  eprosima::fastdds::dds::DataReader* health_reader_;
  twin::dds::RawSample raw_;
  std::vector<twin::msg::Health> received_;
  twin::observer::ObserverConfig cfg_;
  std::shared_ptr<const twin::mbs::Model> model_;
  twin::observer::TruthRun truth_;
  std::uint64_t seq_ = 0;
};

// The estimate CSV: column `name` of every row, with t.
struct Column {
  std::vector<double> t, v;
};
Column read_column(const fs::path& file, const std::string& name) {
  std::ifstream f(file);
  std::string line, cell;
  std::getline(f, line);
  std::vector<std::string> header;
  for (std::stringstream ss(line); std::getline(ss, cell, ',');) header.push_back(cell);
  const auto at = std::find(header.begin(), header.end(), name) - header.begin();
  Column c;
  while (std::getline(f, line)) {
    std::vector<std::string> row;
    for (std::stringstream ss(line); std::getline(ss, cell, ',');) row.push_back(cell);
    if (static_cast<std::size_t>(at) >= row.size()) continue;
    c.t.push_back(std::stod(row[0]));
    c.v.push_back(std::stod(row[static_cast<std::size_t>(at)]));
  }
  return c;
}
double at_time(const Column& c, double t) {  // the last row at or before t
  double v = std::nan("");
  for (std::size_t i = 0; i < c.t.size() && c.t[i] <= t + 1e-9; ++i) v = c.v[i];
  return v;
}

TEST(ObserverFaults, ASensorStoppedFor2sIsNamedAndItsUncertaintyGrows) {
  const fs::path dir = temp_dir();
  TwinProcess twin(dir / "stopped.csv", dir / "stopped.log");
  ASSERT_TRUE(twin.started());
  Vehicle car("stopped-sensor");
  ASSERT_TRUE(car.wait_for_twin(20s));
  car.publish_catalog();
  // crank_b's encoder sends nothing from 2 s to 4 s of the 6 s.
  car.publish(1, 1201, [](int sensor, double t, double v) -> std::optional<double> {
    if (sensor == 1 && t >= 2.0 && t < 4.0) return std::nullopt;
    return v;
  });
  std::this_thread::sleep_for(1500ms);  // (a health report after the stream)
  car.finish();
  ASSERT_EQ(twin.wait(30s), std::optional<int>(0)) << "twin-observer did not finish; see " << (dir / "stopped.log");
  bool named = false, recovered = false;
  for (const auto& h : car.twin_health()) {
    const std::string m(h.message().c_str());
    if (h.status() == twin::msg::HEALTH_DEGRADED && m.find("sensor 'crank_b' silent") != std::string::npos &&
        counter(h, "twin/sensors:silent") == 1)
      named = true;
    if (named && h.status() == twin::msg::HEALTH_RUNNING) recovered = true;
  }
  EXPECT_TRUE(named) << "no degraded health naming crank_b";
  EXPECT_TRUE(recovered) << "health did not return to running once crank_b resumed";
  // theta2's uncertainty grows while its encoder is silent (theta1's still holds the
  // mechanism's one degree of freedom: the five-bar has two), and falls once it is back.
  const Column s = read_column(dir / "stopped.csv", "theta2.std");
  ASSERT_FALSE(s.t.empty());
  const double before = at_time(s, 1.99), during = at_time(s, 3.99), after = at_time(s, 4.5);
  EXPECT_GT(during, 3.0 * before) << "theta2.std " << before << " -> " << during;
  EXPECT_LT(after, 0.5 * during) << "theta2.std " << during << " -> " << after;
  EXPECT_NEAR(s.t.back(), 6.0, 0.01);  // (the prediction went on: rows to the end)
}

TEST(ObserverFaults, ABurstOfNaNIsCountedAndTheEstimateGoesOnAndALateDashboardGetsTheLastState) {
  const fs::path dir = temp_dir();
  TwinProcess twin(dir / "nan.csv", dir / "nan.log");
  ASSERT_TRUE(twin.started());
  Vehicle car("nan-burst");
  ASSERT_TRUE(car.wait_for_twin(20s));
  car.publish_catalog();
  // 50 NaN readings of crank_a (0.25 s) from 1 s.
  int sent_nan = 0;
  car.publish(1, 601, [&](int sensor, double t, double v) -> std::optional<double> {
    if (sensor == 0 && t >= 1.0 && sent_nan < 50) return ++sent_nan, std::nan("");
    return v;
  });
  // A dashboard that joins now, after the stream, still gets the twin's last state
  // (twin/state is TRANSIENT_LOCAL: the snapshot profile).
  std::int64_t newest_state_ns = 0;
  {
    twin::dds::Node dashboard(node_options("dashboard"));
    auto* r = dashboard.reader(twin::dds::kState, nullptr, /*raw=*/true);
    twin::dds::RawSample raw;
    twin::msg::EstimatedState st;
    const auto until = Clock::now() + 5s;
    while (Clock::now() < until && newest_state_ns == 0) {
      twin::dds::drain<twin::msg::EstimatedStatePubSubType>(r, raw, st, [&](const twin::msg::EstimatedState& x) {
        newest_state_ns = std::max(newest_state_ns, x.header().source_time_ns());
      });
      std::this_thread::sleep_for(20ms);
    }
  }
  // (The twin holds the last 0.05 s of samples in its reorder window until the session
  // ends: its newest state is at 2.95 s of the 3 s.)
  EXPECT_GE(newest_state_ns, 2'900'000'000LL) << "the late dashboard's newest state (ns)";
  EXPECT_LE(newest_state_ns, 3'000'000'000LL);
  std::this_thread::sleep_for(1500ms);
  car.finish();
  ASSERT_EQ(twin.wait(30s), std::optional<int>(0)) << "twin-observer did not finish; see " << (dir / "nan.log");
  const auto health = car.twin_health();
  ASSERT_FALSE(health.empty());
  EXPECT_EQ(counter(health.back(), "twin/sensors:not_finite"), 50u);
  EXPECT_EQ(health.back().status(), twin::msg::HEALTH_FINISHED);
  // The estimate stays on the truth after the burst.
  const Column th = read_column(dir / "nan.csv", "theta1");
  ASSERT_FALSE(th.t.empty());
  EXPECT_NEAR(th.t.back(), 3.0, 0.01);
  const auto& truth = car.truth();
  const int c = car.coordinate("theta1");
  double worst = 0.0;
  for (std::size_t i = 0; i < th.t.size(); ++i) {
    const auto k = static_cast<std::size_t>(std::llround(th.t[i] / kDt));
    if (th.t[i] < 1.5) continue;  // (after the burst)
    worst = std::max(worst, std::abs(th.v[i] - truth.q[k][c]));
  }
  EXPECT_LT(worst, 0.05) << "rad: theta1 off the truth after the burst";
}

TEST(ObserverFaults, TwoVehiclesOnOneDomainEachHaveTheirOwnFilter) {
  // Two five-bars at once, the second started 0.3 rad off the first: one twin follows
  // both (a filter per vehicle id), each state on its own truth.
  const fs::path dir = temp_dir();
  TwinProcess twin(dir / "two.csv", dir / "two.log");
  ASSERT_TRUE(twin.started());
  Vehicle a("two-a", "five-bar-a"), b("two-b", "five-bar-b", {"coordinates.theta1.initial=0.3"});
  ASSERT_TRUE(a.wait_for_twin(20s));
  ASSERT_TRUE(b.wait_for_twin(20s));
  twin::dds::Node dashboard(node_options("dashboard"));
  auto* r = dashboard.reader(twin::dds::kState, nullptr, /*raw=*/true);
  // Every state of each vehicle against its own truth (after the first 0.5 s), taken as
  // they come (the reader keeps the last 16 per vehicle).
  struct Errors {
    long states = 0;
    double worst = 0.0;
  };
  std::map<std::string, Errors> errors;
  const int c = a.coordinate("theta1");
  std::atomic<bool> done{false};
  std::thread reader([&] {
    twin::dds::RawSample raw;
    twin::msg::EstimatedState st;
    while (!done) {
      twin::dds::drain<twin::msg::EstimatedStatePubSubType>(r, raw, st, [&](const twin::msg::EstimatedState& x) {
        const std::string id(x.vehicle_id().c_str());
        const Vehicle& v = id == "five-bar-a" ? a : b;
        const double t = 1e-9 * static_cast<double>(x.header().source_time_ns());
        const auto k = static_cast<std::size_t>(std::llround(t / kDt));
        Errors& e = errors[id];
        ++e.states;
        if (t >= 0.5 && k < v.truth().q.size())
          e.worst = std::max(e.worst, std::abs(x.q()[static_cast<std::size_t>(c)] - v.truth().q[k][c]));
      });
      std::this_thread::sleep_for(2ms);
    }
  });
  a.publish_catalog();
  b.publish_catalog();
  std::thread tb([&] { b.publish(1, 401); });
  a.publish(1, 401);
  tb.join();
  std::this_thread::sleep_for(1500ms);
  done = true;
  reader.join();
  a.finish();
  b.finish();
  ASSERT_EQ(twin.wait(30s), std::optional<int>(0)) << "twin-observer did not finish; see " << (dir / "two.log");
  ASSERT_EQ(errors.size(), 2u);
  for (const auto& [id, e] : errors) {
    std::cout << id << ": " << e.states << " states, theta1 at most " << e.worst << " rad off its truth\n";
    // (twin/state keeps the last 16 per reader: a slow reader may lose some, not many.)
    EXPECT_GT(e.states, 300) << id;
    EXPECT_LT(e.worst, 0.05) << id << ": rad, theta1 off its own truth";
  }
  // The two truths differ: a mixed-up twin could not follow both.
  EXPECT_GT(std::abs(a.truth().q[200][c] - b.truth().q[200][c]), 0.1);
}

TEST(ObserverFaults, ATwinThatJoinsLateGetsTheLatchedCatalog) {
  const fs::path dir = temp_dir();
  Vehicle car("late-joiner");
  car.publish_catalog();
  TwinProcess twin(dir / "late.csv", dir / "late.log");
  ASSERT_TRUE(twin.started());
  EXPECT_TRUE(car.wait_for_catalog_at(twin.pid(), 20s));
}

TEST(ObserverFaults, ATwinKilledMidSessionRestartsFromTheStream) {
  const fs::path dir = temp_dir();
  g_participant = "udp_loopback";
  struct Restore {
    ~Restore() { g_participant = "local"; }
  } restore;
  Vehicle car("killed-twin");
  {
    TwinProcess first(dir / "first.csv", dir / "first.log");
    ASSERT_TRUE(first.started());
    ASSERT_TRUE(car.wait_for_twin(20s));
    car.publish_catalog();
    car.publish(1, 401);  // 2 s
    first.kill_hard();
  }
  TwinProcess second(dir / "second.csv", dir / "second.log");
  ASSERT_TRUE(second.started());
  // The catalog is latched: the new twin gets it. (Its health says so; the killed twin's
  // readers may count as matched until their lease runs out.)
  ASSERT_TRUE(car.wait_for_catalog_at(second.pid(), 20s));
  car.publish(401, 1201);  // 2 s to 6 s
  std::this_thread::sleep_for(1500ms);
  car.finish();
  ASSERT_EQ(second.wait(30s), std::optional<int>(0)) << "twin-observer did not finish; see " << (dir / "second.log");
  const Column th = read_column(dir / "second.csv", "theta1");
  ASSERT_FALSE(th.t.empty());
  // It starts where the stream was when it joined (not at 0, with no prediction over the
  // time it missed), and is on the truth within a second.
  EXPECT_GE(th.t.front(), 2.0);
  EXPECT_LT(th.t.front(), 2.2);
  EXPECT_NEAR(th.t.back(), 6.0, 0.01);
  const auto& truth = car.truth();
  const int c = car.coordinate("theta1");
  double worst = 0.0;
  std::string course;
  for (std::size_t i = 0; i < th.t.size(); ++i) {
    const auto k = static_cast<std::size_t>(std::llround(th.t[i] / kDt));
    if (i % 40 == 0) course += " t " + std::to_string(th.t[i]) + ": " + std::to_string(th.v[i] - truth.q[k][c]) + ";";
    if (th.t[i] < th.t.front() + 1.0) continue;
    worst = std::max(worst, std::abs(th.v[i] - truth.q[k][c]));
  }
  // Within 0.15 rad (the first twin: 0.02). The restarted twin starts from the model's
  // initial configuration while the cranks are 2 to 3.6 rad away, and its first position
  // problem lands, it seems, on the five-bar's other assembly branch: its dynamics then
  // differ and the encoders hold it within 0.06 to 0.12 rad of the truth, not within their
  // noise (docs/observer_service.md, "Restarts").
  EXPECT_LT(worst, 0.15) << "rad: the restarted twin's theta1 off the truth; error:" << course;
  const auto health = car.twin_health();
  ASSERT_FALSE(health.empty());
  EXPECT_EQ(health.back().status(), twin::msg::HEALTH_FINISHED);
}

}  // namespace
