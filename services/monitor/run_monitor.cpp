// twin-monitor over DDS: wire samples -> MonitorEngine -> twin/metrics/*.
//
// One thread does everything: it takes the samples of every reader in turn (no
// listeners), so the engine needs no locks and a session's end (twin-ingest FINISHED on
// twin/health) is handled after every sensor batch that came before it: twin-ingest
// reports FINISHED only once each reader acknowledged its samples, so they are in our
// reader's history by then, and one more pass over the readers takes them.
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <fstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "catalogPubSubTypes.h"
#include "healthPubSubTypes.h"
#include "metricsPubSubTypes.h"
#include "sensorsPubSubTypes.h"
#include "services/common/health.hpp"
#include "services/common/state_view.hpp"
#include "services/common/raw_type.hpp"
#include "services/common/shutdown.hpp"
#include "services/common/typed_io.hpp"
#include "services/monitor/engine.hpp"
#include "services/monitor/monitor_service.hpp"

namespace twin::services {

namespace {

using eprosima::fastdds::dds::DataReader;
using eprosima::fastdds::dds::SampleInfo;
using eprosima::fastrtps::types::ReturnCode_t;
constexpr std::string_view kState = "twin/state";
constexpr std::string_view kComfort = "twin/metrics/comfort";
constexpr std::string_view kValidation = "twin/metrics/validation";

using dds::drain;

twin::msg::NamedValue named(const std::string& name, double value, const std::string& unit) {
  twin::msg::NamedValue v;
  v.name(name);
  v.value(value);
  v.std_dev(0.0 / 0.0);
  v.unit(unit);
  return v;
}

void fill(twin::msg::ComfortMetrics& msg, const monitor::ComfortReport& r, std::uint64_t seq) {
  const auto& c = r.metrics;
  msg.vehicle_id(r.vehicle_id);
  msg.channel(r.channel);
  msg.header().session_id(r.session_id);
  msg.header().sequence_number(seq);
  msg.header().source_time_ns(r.to_ns);
  msg.origin("measured");
  msg.weighting(metrics::to_string(r.setup.weighting));
  msg.from_ns(r.from_ns);
  msg.to_ns(r.to_ns);
  msg.a_w(c.aw);
  msg.running_rms(c.running_linear);
  msg.mtvv(c.mtvv);
  msg.vdv(c.vdv);
  msg.crest_factor(c.crest_factor);
  msg.mtvv_ratio(c.mtvv_ratio);
  msg.vdv_ratio(c.vdv_ratio);
  msg.axis_factor(r.setup.k);
  msg.vector_sum(r.vector_sum);
  msg.comfort_band(monitor::comfort_band(std::isfinite(r.vector_sum) ? r.vector_sum : r.setup.k * c.aw));
  msg.final_summary(r.final_summary);
  auto& x = msg.extra();
  x.clear();
  x.push_back(named("samples", static_cast<double>(c.samples), "1"));
  x.push_back(named("k_a_w", r.setup.k * c.aw, "m/s^2"));
  x.push_back(named("running_rms_exponential", c.running_exponential, "m/s^2"));
  x.push_back(named("mtvv_exponential", c.mtvv_exponential, "m/s^2"));
  x.push_back(named("msdv", c.msdv, "m/s^1.5"));
  x.push_back(named("peak", c.peak, "m/s^2"));
  x.push_back(named("additional_methods_apply", c.additional_methods_apply ? 1.0 : 0.0, "1"));
  x.push_back(named("weighting_valid_up_to", r.valid_up_to_hz, "Hz"));
  x.push_back(named("weighting_rate", r.weighting_rate_hz, "Hz"));
  x.push_back(named("nan_skipped", static_cast<double>(r.nan_skipped), "1"));
  x.push_back(named("time_gaps", static_cast<double>(r.gaps), "1"));
}

void fill(twin::msg::ValidationMetrics& msg, const monitor::ValidationReport& r, std::uint64_t seq) {
  const auto& v = r.metrics;
  msg.vehicle_id(r.vehicle_id);
  msg.channel(r.channel);
  msg.header().session_id(r.session_id);
  msg.header().sequence_number(seq);
  msg.header().source_time_ns(r.to_ns);
  msg.model_signal(r.model_signal);
  msg.from_ns(r.from_ns);
  msg.to_ns(r.to_ns);
  msg.samples(v.samples);
  msg.rmse(v.rmse);
  msg.nrmse(v.nrmse);
  msg.nrmse_normaliser(metrics::to_string(v.normaliser));
  msg.theil_u(v.theil_u);
  msg.theil_um(v.theil_um);
  msg.theil_us(v.theil_us);
  msg.theil_uc(v.theil_uc);
  msg.sprague_geers_m(v.sg_magnitude);
  msg.sprague_geers_p(v.sg_phase);
  msg.sprague_geers_c(v.sg_combined);
  msg.russell_m(v.russell_magnitude);
  msg.russell_p(v.russell_phase);
  msg.russell_c(v.russell_comprehensive);
  msg.correlation(v.pearson_r);
  msg.final_summary(r.final_summary);
  auto& x = msg.extra();
  x.clear();
  x.push_back(named("mean_error", v.mean_error, ""));
  x.push_back(named("max_abs_error", v.max_abs_error, ""));
  x.push_back(named("nrmse_normaliser_value", v.normaliser_value, ""));
}

}  // namespace

int run_monitor(const MonitorOptions& o) {
  monitor::MonitorConfig config;
  try {
    if (!o.config.empty()) config = monitor::MonitorConfig::load(o.config);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  if (o.idle_timeout_s >= 0) config.idle_timeout_s = o.idle_timeout_s;
  monitor::MonitorEngine engine(config, [](monitor::MonitorEngine::Level level, const std::string& text) {
    if (level == monitor::MonitorEngine::Level::warn) spdlog::warn("{}", text);
    else spdlog::info("{}", text);
  });

  dds::Node node(o.node);
  DataReader* r_catalog = node.reader(dds::kCatalog, nullptr, /*raw=*/true);
  DataReader* r_sensors = node.reader(dds::kSensors, nullptr, /*raw=*/true);
  DataReader* r_state = node.reader(kState, nullptr, /*raw=*/true);
  DataReader* r_health = node.reader(dds::kHealth, nullptr, /*raw=*/true);
  // By-wire commands are not evaluated (yet); the reader makes twin-ingest's
  // --wait-subscribers count the monitor, and its samples are only counted.
  DataReader* r_bywire = node.reader(dds::kByWire, nullptr, /*raw=*/true);
  std::atomic<std::uint64_t> bywire_samples{0};
  dds::TypedWriter<twin::msg::ComfortMetricsPubSubType> w_comfort(node, kComfort);
  dds::TypedWriter<twin::msg::ValidationMetricsPubSubType> w_validation(node, kValidation);

  std::atomic<long> unreadable_states{0};  // twin/state samples whose bytes are no EstimatedState
  // Health counters are read from the heartbeat thread: a snapshot under a mutex.
  std::mutex snapshot_mutex;
  monitor::EngineCounters snapshot;
  std::uint64_t published_comfort = 0, published_validation = 0;
  dds::HealthReporter health(node, "", "", [&] {
    std::lock_guard lock(snapshot_mutex);
    dds::HealthReport r;
    r.state = snapshot.refused.empty() ? dds::HealthState::running : dds::HealthState::degraded;
    r.counters.push_back({std::string(dds::kSensors), snapshot.samples, snapshot.missing_batches,
                          snapshot.nan_skipped + snapshot.refused_samples});
    r.counters.push_back({"twin/sensors:time_gaps", snapshot.gaps, snapshot.gap_samples, 0});
    r.counters.push_back({std::string(kState), snapshot.states, 0, static_cast<std::uint64_t>(unreadable_states.load())});
    r.counters.push_back({std::string(dds::kByWire), bywire_samples.load(), 0, 0});
    r.counters.push_back({std::string(kComfort), published_comfort, 0, 0});
    r.counters.push_back({std::string(kValidation), published_validation, 0, 0});
    std::string msg;
    for (const auto& s : snapshot.refused) msg += (msg.empty() ? "refused: " : "; ") + s;
    r.message = msg.empty() ? "running" : msg;
    return r;
  });
  spdlog::info("monitoring (domain {}, profile '{}', config '{}')", node.domain(), o.node.participant_profile,
               o.config.empty() ? "defaults" : o.config);

  const auto stop = [] { return dds::Shutdown::requested(); };
  dds::RawSample raw;
  twin::msg::Catalog catalog_msg;
  twin::msg::SensorBatch batch_msg;
  dds::StateView state_view;
  twin::msg::Health health_msg;
  twin::msg::ComfortMetrics comfort_msg;
  twin::msg::ValidationMetrics validation_msg;
  std::map<std::string, std::uint64_t> seq_comfort, seq_validation;  // per vehicle
  nlohmann::json summaries = nlohmann::json::array();
  bool failed = false;

  // The wall time of each vehicle's newest twin/state sample (the session end waits for
  // the twin: below).
  std::map<std::string, std::chrono::steady_clock::time_point> last_state_at;
  const auto take_data = [&]() -> std::size_t {
    std::size_t n = 0;
    n += drain<twin::msg::CatalogPubSubType>(r_catalog, raw, catalog_msg, [&](const twin::msg::Catalog& c) {
      monitor::SessionCatalog sc;
      sc.vehicle_id = c.vehicle_id();
      sc.session_id = c.header().session_id();
      sc.start_ns = c.header().source_time_ns();
      for (const auto& ch : c.channels()) {
        monitor::CatalogChannel cc;
        cc.id = ch.channel_id();
        cc.name = ch.name();
        cc.quantity = ch.quantity();
        cc.unit = ch.unit();
        cc.source_unit = ch.source_unit();
        cc.body = ch.body();
        cc.location = ch.location();
        cc.axis = ch.axis();
        cc.rate_hz = ch.nominal_rate_hz();
        cc.bywire_role = ch.bywire_role();
        cc.provenance = ch.source();
        sc.channels.push_back(std::move(cc));
      }
      engine.on_catalog(sc);
    });
    n += drain<twin::msg::SensorBatchPubSubType>(r_sensors, raw, batch_msg, [&](const twin::msg::SensorBatch& b) {
      monitor::BatchView v;
      v.vehicle_id = b.vehicle_id();
      v.session_id = b.header().session_id();
      v.sequence = b.header().sequence_number();
      v.channel = b.channel_id();
      v.first_index = b.first_sample_index();
      v.first_time_ns = b.first_time_ns();
      v.period_ps = b.sample_period_ps();
      v.times_ns = std::span<const std::int64_t>(b.sample_times_ns().data(), b.sample_times_ns().size());
      v.values = std::span<const double>(b.values().data(), b.values().size());
      engine.on_batch(v);
    });
    {
      // (Read in place, dds::read_state_view: the twin's 1 kHz of 6 kB states with 130
      // names each cost this service a fifth of its CPU through the generated type.)
      SampleInfo info;
      while (r_state->take_next_sample(&raw, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if (!dds::read_state_view(raw.bytes, state_view)) {
          if (unreadable_states++ == 0) spdlog::warn("{}: a sample that is no EstimatedState ({} bytes): skipped, counted as rejected", kState, raw.bytes.size());
          continue;
        }
        const dds::StateView& s = state_view;
        ++n;
        last_state_at[std::string(s.vehicle_id)] = std::chrono::steady_clock::now();
        monitor::StateView v;
        v.vehicle_id = s.vehicle_id;
        v.session_id = s.session_id;
        v.time_ns = s.source_time_ns;
        v.lookup = [&s](const std::string& name) -> std::optional<std::pair<double, std::string>> {
          for (const auto& out : s.outputs) {
            if (out.name == name) return std::make_pair(out.value, std::string(out.unit));
          }
          for (std::size_t i = 0; i < s.coordinate_names.size() && i < s.q.size(); ++i) {
            if (s.coordinate_names[i] == name) return std::make_pair(s.q[i], std::string());
          }
          return std::nullopt;
        };
        engine.on_state(v);
      }
    }
    {
      SampleInfo info;
      while (r_bywire->take_next_sample(&raw, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) ++bywire_samples, ++n;
      }
    }
    return n;
  };
  // Producers that ended a session: vehicle ids ("" : a replay, every vehicle).
  std::vector<std::string> ended;
  // A session whose producer ended still gets the twin's states of its end: a twin works
  // through what it was sent after the producer is done (at full speed, seconds of it).
  // It ends once no state of the vehicle has come for kStateQuiet, or kStateWait after the
  // producer's end at the latest (no state at all: at once).
  std::vector<std::pair<std::string, std::chrono::steady_clock::time_point>> ending;
  constexpr auto kStateQuiet = std::chrono::seconds(1), kStateWait = std::chrono::seconds(30);
  const auto take_health = [&] {
    drain<twin::msg::HealthPubSubType>(r_health, raw, health_msg, [&](const twin::msg::Health& h) {
      if (std::string(h.service()).rfind("twin-ingest", 0) != 0) return;
      if (h.status() == twin::msg::HEALTH_FINISHED || h.status() == twin::msg::HEALTH_FAILED) {
        ended.push_back(std::string(h.vehicle_id()));
        spdlog::info("{} (pid {}) reports the end of session '{}' of vehicle '{}': {}", std::string(h.service()),
                     h.pid(), std::string(h.header().session_id()), std::string(h.vehicle_id()),
                     std::string(h.message()));
      }
    });
  };
  const auto publish = [&] {
    for (const auto& r : engine.take_comfort()) {
      fill(comfort_msg, r, ++seq_comfort[r.vehicle_id]);
      if (w_comfort.write(comfort_msg, r.to_ns, stop) == ReturnCode_t::RETCODE_OK) {
        std::lock_guard lock(snapshot_mutex);
        ++published_comfort;
      }
    }
    for (const auto& r : engine.take_validation()) {
      fill(validation_msg, r, ++seq_validation[r.vehicle_id]);
      if (w_validation.write(validation_msg, r.to_ns, stop) == ReturnCode_t::RETCODE_OK) {
        std::lock_guard lock(snapshot_mutex);
        ++published_validation;
      }
    }
    for (auto& s : engine.take_summaries()) summaries.push_back(std::move(s));
    std::lock_guard lock(snapshot_mutex);
    snapshot = engine.counters();
  };

  const auto start = std::chrono::steady_clock::now();
  std::uint64_t finished_sessions = 0;
  try {
    while (!stop()) {
      take_health();
      const std::size_t n = take_data();
      if (!ended.empty()) {
        take_data();  // whatever arrived before the end was reported
        for (const auto& v : ended) ending.emplace_back(v, std::chrono::steady_clock::now());
        ended.clear();
      }
      for (auto it = ending.begin(); it != ending.end();) {
        const auto now = std::chrono::steady_clock::now();
        auto last = std::chrono::steady_clock::time_point::min();
        for (const auto& [vehicle, at] : last_state_at)
          if (it->first.empty() || vehicle == it->first) last = std::max(last, at);
        const bool quiet = last == std::chrono::steady_clock::time_point::min() || now - last >= kStateQuiet;
        if (!quiet && now - it->second < kStateWait) {
          ++it;
          continue;
        }
        engine.finish(it->first, quiet ? "twin-ingest finished" : "twin-ingest finished (the twin's states still coming after 30 s)");
        it = ending.erase(it);
      }
      engine.finish_idle(std::chrono::steady_clock::now());
      publish();
      if (summaries.size() > finished_sessions) {
        finished_sessions = summaries.size();
        if (!o.summary_json.empty()) std::ofstream(o.summary_json) << summaries.dump(2) << "\n";
        if (o.exit_on_end && engine.active_sessions() == 0) break;
      }
      if (o.duration_s > 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= o.duration_s) {
        break;
      }
      if (n == 0) dds::Shutdown::wait_for(std::chrono::milliseconds(2));
    }
    // Stopped (signal, --duration): the sessions still open get their summary too.
    if (engine.active_sessions() > 0) {
      take_data();
      engine.finish("", stop() ? "monitor stopped" : "monitor duration reached");
      publish();
      if (!o.summary_json.empty()) std::ofstream(o.summary_json) << summaries.dump(2) << "\n";
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    failed = true;
  }
  for (auto* w : {w_comfort.get(), w_validation.get()}) w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  const auto totals = engine.counters();
  health.finish(failed ? dds::HealthState::failed : dds::HealthState::finished, failed ? "failed" : "monitor stopped");
  std::printf("twin-monitor: %zu sessions, %llu samples, %llu NaN skipped, %llu time gaps, %llu comfort and %llu "
              "validation messages, %zu refused\n",
              summaries.size(), static_cast<unsigned long long>(totals.samples),
              static_cast<unsigned long long>(totals.nan_skipped), static_cast<unsigned long long>(totals.gaps),
              static_cast<unsigned long long>(published_comfort), static_cast<unsigned long long>(published_validation),
              totals.refused.size());
  std::fflush(stdout);
  return failed ? 1 : 0;
}

}  // namespace twin::services
