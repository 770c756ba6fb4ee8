// twin-observer over DDS: twin/catalog + twin/sensors + twin/bywire -> TwinEngine (one per
// vehicle and session) -> twin/state, twin/innovation, twin/health.
//
// A receiver thread takes the readers' samples as they come (input_receiver.hpp); the
// engine thread works through them in that order (the engines need no locks), advances
// the engines past what their reorder windows have closed on, and publishes. A session
// ends when the twin-ingest that sends it reports FINISHED or FAILED on twin/health (it
// does so once every reader acknowledged its samples, and the receiver queues it after
// them), when a new session of the vehicle begins,
// after --idle-timeout, or on a signal; its engine then applies everything it holds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "bywirePubSubTypes.h"
#include "catalogPubSubTypes.h"
#include "healthPubSubTypes.h"
#include "innovationPubSubTypes.h"
#include "sensorsPubSubTypes.h"
#include "statePubSubTypes.h"
#include "services/common/async_writer.hpp"
#include "services/common/health.hpp"
#include "services/common/shutdown.hpp"
#include "services/observer/estimate_csv.hpp"
#include "services/observer/input_receiver.hpp"
#include "services/observer/observer_service.hpp"
#include "services/observer/terrain_input.hpp"
#include "services/observer/twin_engine.hpp"
#include "twin/models/model_file.hpp"
#include "twin/observer/state_outputs.hpp"

namespace twin::services {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::string_view kInnovation = "twin/innovation";
// Batches of a vehicle whose catalog has not come yet are kept, up to this many.
constexpr std::size_t kPendingBatches = 100000;
// Inputs taken off the readers and not yet worked through (InputReceiver's bound): about
// 10 s of the car's stream at full rate.
constexpr std::size_t kQueuedInputs = 8192;
// twin/state and twin/innovation messages handed to their writers' threads and not yet
// written (AsyncWriter's slots): a 20 ms burst of the car's 1 kHz updates, three times.
constexpr std::size_t kWriterSlots = 64;
// More inputs than this in one take: the engine is behind the stream (at the session's
// pace, a take finds the few batches of the last 20 ms: 1 to 10 on the car).
constexpr std::size_t kBacklogItems = 64;

struct VehicleTwin {
  std::string vehicle, session;
  std::unique_ptr<TwinEngine> engine;
  std::unique_ptr<observer::StateOutputs> outputs;  // chassis states, model outputs, tire forces, spring travel
  observer::StateOutputs::Values values;             // at the last update (on_update)
  std::unique_ptr<EstimateCsv> csv;
  std::uint64_t seq_state = 0, seq_innovation = 0;
  std::int64_t last_state_ns = INT64_MIN;
  std::int64_t last_update_ns = INT64_MIN;  // (published at the session's end when the state rate skipped it)
  Clock::time_point last_data = Clock::now();
  bool ended = false;
  long bywire_samples = 0;
  std::set<int> silent;  // sensors silent at the last check (logged when it changes)
};

}  // namespace

int run_observer_service(const ObserverServiceOptions& o) {
  // Bad input first, before any DDS: the files.
  observer::ObserverConfig cfg;
  std::shared_ptr<const mbs::Model> model;
  EngineOptions eo;
  std::optional<std::string> terrain_map;  // the model's road comes from twin/terrain/mesh
  try {
    cfg = observer::load_observer_config(o.observer);
    terrain_map = models::terrain_map(o.model, filter_model_overrides(o.overrides, cfg));
    // (A terrain road is compiled in once its mesh has come, over DDS below.)
    // (Until then, for the checks below, a stand-in: a flat mesh 20 km across.)
    std::shared_ptr<const road::Surface> stand_in;
    if (terrain_map) {
      road::TriangleMesh flat;
      flat.vertices = {{-1e4, -1e4, 0}, {1e4, -1e4, 0}, {1e4, 1e4, 0}, {-1e4, 1e4, 0}};
      flat.triangles = {{0, 1, 2}, {0, 2, 3}};
      stand_in = std::make_shared<road::MeshSurface>(flat);
    }
    model = load_filter_model(o.model, o.overrides, cfg, stand_in);
    eo.reorder_window_s = o.reorder_window_s;
    eo.silence_s = o.silence_s;
    eo.inputs = parse_input_hold(o.inputs);
    eo.filter = o.filter;
    TwinEngine probe(model, cfg, eo);  // (the filter and inputs build: refused here, not per vehicle)
    observer::StateOutputs probe_outputs(probe.model(), cfg.chassis, cfg.output_select);
    spdlog::info("twin/state carries {} outputs besides the coordinates", probe_outputs.size());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }

  dds::Node node(o.node);
  if (terrain_map) {
    // The road mesh first: the model's wheels are compiled over it.
    try {
      std::string map;
      auto mesh = std::make_shared<const road::MeshSurface>(
          receive_terrain(node, *terrain_map, o.terrain_timeout_s, [] { return dds::Shutdown::requested(); }, &map));
      model = load_filter_model(o.model, o.overrides, cfg, mesh);
      spdlog::info("the model's road is the mesh '{}' of twin/terrain/mesh", map);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 2;
    }
  }
  using eprosima::fastdds::dds::DataReader;
  DataReader* r_catalog = node.reader(dds::kCatalog, nullptr, /*raw=*/true);
  DataReader* r_sensors = node.reader(dds::kSensors, nullptr, /*raw=*/true);
  DataReader* r_bywire = node.reader(dds::kByWire, nullptr, /*raw=*/true);
  DataReader* r_health = node.reader(dds::kHealth, nullptr, /*raw=*/true);
  std::map<std::string, VehicleTwin> twins;
  std::map<std::string, std::vector<twin::msg::SensorBatch>> pending;  // before their catalog
  std::mutex snapshot_mutex;  // the health report reads these from its thread
  struct Snapshot {
    long sensors = 0, late = 0, out_of_order = 0, gated = 0, not_finite = 0, unknown = 0, updates = 0, failed = 0;
    long states = 0, innovations = 0, bywire = 0, dropped_pending = 0, silent = 0, vehicles = 0;
    std::string silence;  // which sensors, of which vehicle, since when
    double real_time_factor = 0.0 / 0.0, latency_p50_ms = 0.0 / 0.0, latency_p99_ms = 0.0 / 0.0;
    std::string problem;
  } snap;
  long dropped_pending = 0;
  // The latencies since the last percentiles (refresh_snapshot takes them into snap), and
  // the whole run's, the same less the filter's compute since the arrival, and less the
  // named outputs' too (what the service adds: queueing, publishing, the CSV), for
  // --summary-json. The state writer's thread appends them.
  std::mutex latency_mutex;
  std::vector<double> latencies_ms;
  std::vector<double> run_latency_ms, run_overhead_ms, run_service_ms;
  double filter_at_arrival = 0.0;  // s of filter compute, all vehicles, at the newest arrival
  double output_seconds = 0.0, outputs_at_arrival = 0.0;  // the same of the named outputs (StateOutputs)
  InputReceiver* receiver_ptr = nullptr;  // (made once the handlers it feeds are)
  Clock::time_point percentiles_at = Clock::now();
  dds::HealthReporter health(node, o.vehicle, "", [&] {
    std::lock_guard lock(snapshot_mutex);
    dds::HealthReport r;
    r.state = snap.problem.empty() && snap.silence.empty() ? dds::HealthState::running : dds::HealthState::degraded;
    r.real_time_factor = snap.real_time_factor;
    r.counters.push_back({std::string(dds::kSensors), static_cast<std::uint64_t>(snap.sensors), static_cast<std::uint64_t>(snap.late),
                          static_cast<std::uint64_t>(snap.not_finite + snap.gated)});
    r.counters.push_back({"twin/sensors:late", static_cast<std::uint64_t>(snap.late), 0, 0});
    r.counters.push_back({"twin/sensors:out_of_order", static_cast<std::uint64_t>(snap.out_of_order), 0, 0});
    r.counters.push_back({"twin/sensors:gated", static_cast<std::uint64_t>(snap.gated), 0, 0});
    r.counters.push_back({"twin/sensors:not_finite", static_cast<std::uint64_t>(snap.not_finite), 0, 0});
    // (unused: samples of channels the observer file reads for no sensor or input, such as a
    // synthetic session's truth; dropped: batches that waited for a catalog that never came.)
    r.counters.push_back({"twin/sensors:unused", static_cast<std::uint64_t>(snap.unknown), 0, 0});
    r.counters.push_back({"twin/sensors:dropped", static_cast<std::uint64_t>(snap.dropped_pending), 0, 0});
    r.counters.push_back({"twin/sensors:silent", static_cast<std::uint64_t>(snap.silent), 0, 0});
    r.counters.push_back({std::string(dds::kCatalog), static_cast<std::uint64_t>(snap.vehicles), 0, 0});  // (vehicles followed)
    r.counters.push_back({std::string(dds::kByWire), static_cast<std::uint64_t>(snap.bywire), 0, 0});
    r.counters.push_back({std::string(dds::kState), static_cast<std::uint64_t>(snap.states), 0, 0});
    r.counters.push_back({std::string(kInnovation), static_cast<std::uint64_t>(snap.innovations), 0, 0});
    char buf[160];
    std::snprintf(buf, sizeof buf, "updates %ld; latency p50 %.3f ms, p99 %.3f ms", snap.updates, snap.latency_p50_ms, snap.latency_p99_ms);
    r.message = buf;
    if (!snap.silence.empty()) r.message = snap.silence + "; " + r.message;
    if (!snap.problem.empty()) r.message = snap.problem + "; " + r.message;
    return r;
  });
  const double state_rate_hz = o.state_rate_hz >= 0.0 ? o.state_rate_hz : cfg.state_rate;
  spdlog::info("observing {} with {} (domain {}, profile '{}', reorder window {} s, twin/state {})",
               o.vehicle.empty() ? "every vehicle" : o.vehicle, o.observer, node.domain(), o.node.participant_profile,
               o.reorder_window_s, state_rate_hz > 0.0 ? fmt::format("at {} Hz of source time", state_rate_hz) : "at every update");

  const auto stop = [] { return dds::Shutdown::requested(); };
  // twin/state and twin/innovation are serialized and written on threads of their own
  // (async_writer.hpp): the engine thread hands a filled message over and goes on with
  // the next update. Except the states while the engine keeps up with its inputs (no
  // backlog of them): it writes those itself (a writer thread can wait milliseconds for a
  // core that the recorder holds: at 1 kHz, p99 beyond the compute 2.4 to 2.5 ms with every
  // state from the writer thread, 1.3 to 1.8 ms so).
  // A state's latency is taken just before it is serialized: from the newest arrival to
  // its publication, less the filter's (and the outputs') compute between that arrival
  // and the hand-off.
  struct StateStamp {
    Clock::time_point arrival;
    double filter_s = 0.0, compute_s = 0.0;
    bool timed = true;  // (a session's last state, sent at its end, is no latency sample)
  };
  struct NoStamp {};
  dds::AsyncWriter<twin::msg::EstimatedStatePubSubType, StateStamp> w_state(
      node, dds::kState, kWriterSlots, stop, [&](twin::msg::EstimatedState& m, const StateStamp& s) {
        const double latency = std::chrono::duration<double, std::milli>(Clock::now() - s.arrival).count();
        m.latency_ms(latency);
        if (!s.timed) return;
        std::lock_guard lock(latency_mutex);
        latencies_ms.push_back(latency);
        run_latency_ms.push_back(latency);
        run_overhead_ms.push_back(latency - 1e3 * s.filter_s);
        run_service_ms.push_back(latency - 1e3 * s.compute_s);
      });
  dds::AsyncWriter<twin::msg::InnovationPubSubType, NoStamp> w_innovation(node, kInnovation, kWriterSlots, stop);
  const auto wall_start = Clock::now();
  double source_advanced = 0.0;  // s of source time the engines advanced, all vehicles
  std::vector<twin::msg::Innovation> pending_innovations;
  std::size_t n_pending = 0;
  Clock::time_point newest_arrival = Clock::now();
  bool backlog = false;  // the last take of inputs found more than kBacklogItems queued
  std::optional<Clock::time_point> first_arrival;  // of the run's first sensor batch

  const auto filter_total = [&] {
    double s = 0.0;
    for (const auto& [id, v] : twins) s += v.engine->counts().filter_seconds;
    return s;
  };
  const auto publish_state = [&](VehicleTwin& v, std::int64_t t_ns, bool timed = true) {
    TwinEngine& e = *v.engine;
    observer::Filter& f = e.filter();
    const mbs::Data& d = f.estimate();
    const mbs::Model& m = e.model();
    twin::msg::EstimatedState& state_msg = w_state.acquire();  // (a pooled message: its sequences keep their storage)
    state_msg.vehicle_id(v.vehicle);
    state_msg.header().session_id(v.session);
    state_msg.header().sequence_number(++v.seq_state);
    state_msg.header().source_time_ns(t_ns);
    state_msg.model(m.name);
    state_msg.filter(f.name());
    auto& names = state_msg.coordinate_names();
    if (names.size() != static_cast<std::size_t>(m.nq)) {
      names.clear();
      for (const auto& c : m.coords) names.push_back(c.name);
    }
    state_msg.q().assign(d.q.data(), d.q.data() + m.nq);
    state_msg.qd().assign(d.qd.data(), d.qd.data() + m.nq);
    // Standard deviations of every coordinate and velocity: the filter's P through R (at
    // the outputs' std_rate, StateOutputs::evaluate).
    state_msg.q_std().assign(v.values.q_std.data(), v.values.q_std.data() + m.nq);
    state_msg.qd_std().assign(v.values.qd_std.data(), v.values.qd_std.data() + m.nq);
    // The outputs' names and units are written once (every vehicle's twin has the same
    // model and observer file), their values at each state.
    auto& outs = state_msg.outputs();
    const std::size_t n_out = v.values.value.size();
    if (outs.size() != n_out) {
      outs.resize(n_out);
      for (std::size_t k = 0; k < n_out; ++k) {
        outs[k].name(v.outputs->names()[k]);
        outs[k].unit(v.outputs->units()[k]);
      }
    }
    for (std::size_t k = 0; k < n_out; ++k) {
      outs[k].value(v.values.value[k]);
      outs[k].std_dev(v.values.std[k]);
    }
    state_msg.real_time_factor(snap.real_time_factor);
    const double filter_since = filter_total() - filter_at_arrival;
    w_state.commit(t_ns, StateStamp{newest_arrival, filter_since, filter_since + output_seconds - outputs_at_arrival, timed},
                   !backlog);
  };

  // The outputs and their standard deviations at the filter's estimate, for the CSV row and the state.
  const auto evaluate_outputs = [&](VehicleTwin& v) {
    const auto t_outputs = Clock::now();
    v.outputs->evaluate(v.engine->filter(), v.values, cfg.output_std_rate > 0.0 ? 1.0 / cfg.output_std_rate : 0.0);
    output_seconds += std::chrono::duration<double>(Clock::now() - t_outputs).count();
  };

  const auto on_update = [&](VehicleTwin& v, const EngineUpdate& u) {
    observer::Filter& f = v.engine->filter();
    if (receiver_ptr) receiver_ptr->set_clocks(filter_total(), output_seconds);
    const double period_ns = state_rate_hz > 0.0 ? 1e9 / state_rate_hz : 0.0;
    v.last_update_ns = u.t_ns;
    const bool publish = v.last_state_ns == INT64_MIN || static_cast<double>(u.t_ns - v.last_state_ns) >= period_ns - 0.5;
    if (publish || v.csv) evaluate_outputs(v);  // (once for both)
    if (v.csv) v.csv->row(u, f, &v.values);
    if (publish) {
      publish_state(v, u.t_ns);
      v.last_state_ns = u.t_ns;
    }
    // twin/innovation: one sample per update, with each reading it took (the outcome lists
    // the finite ones, in order; an update of none has no innovation).
    if (u.outcome.innovation.empty()) return;
    // (Keeping up, they wait for the end of the advance: a state written after the
    // innovations of the updates before it in a burst waited for them, p99 beyond the
    // filter 3.8-4.0 ms against 1.4-1.6 ms with them after the burst. The first n_pending
    // are this advance's; the messages are kept for their storage.)
    if (!backlog && n_pending == pending_innovations.size()) pending_innovations.emplace_back();
    twin::msg::Innovation& m = backlog ? w_innovation.acquire() : pending_innovations[n_pending++];
    m.vehicle_id(v.vehicle);
    m.header().session_id(v.session);
    m.header().sequence_number(++v.seq_innovation);
    m.header().source_time_ns(u.t_ns);
    auto& readings = m.readings();
    readings.resize(u.outcome.innovation.size());
    for (std::size_t a = 0, k = 0; a < u.readings.size() && k < readings.size(); ++a) {
      const observer::Measurement& r = u.readings[a];
      if (!std::isfinite(r.value)) continue;
      twin::msg::SensorInnovation& x = readings[k];
      x.sensor(v.engine->config().sensors[static_cast<std::size_t>(r.sensor)].spec.name);
      x.channel_id(v.engine->channel_of(r.sensor));
      const double nu = u.outcome.innovation[k], var = u.outcome.innovation_var[k];
      x.measured(r.value);
      x.predicted(r.value - nu);
      x.innovation(nu);
      x.innovation_std(std::sqrt(var));
      x.nis(nu * nu / var);
      x.rejected(!u.outcome.accepted[k]);
      ++k;
    }
    m.nis(u.outcome.nis);
    m.dof(static_cast<std::uint32_t>(u.outcome.used));
    if (backlog) w_innovation.commit(u.t_ns, NoStamp{});
  };

  const auto advance = [&](VehicleTwin& v, bool flush) {
    const double t0 = v.engine->started() ? v.engine->filter().time() : 0.0;
    v.engine->advance(flush, [&](const EngineUpdate& u) { on_update(v, u); });
    if (v.engine->started()) source_advanced += v.engine->filter().time() - t0;
    w_state.kick();
    w_innovation.kick();
    for (std::size_t k = 0; k < n_pending; ++k) {
      const std::int64_t t_ns = pending_innovations[k].header().source_time_ns();
      std::swap(w_innovation.acquire(), pending_innovations[k]);
      w_innovation.commit(t_ns, NoStamp{}, /*here=*/true);
    }
    n_pending = 0;
  };

  std::vector<double> window_ms;  // (refresh_snapshot's: the latencies it sorts)
  const auto refresh_snapshot = [&](bool final) {
    std::lock_guard lock(snapshot_mutex);
    long sensors = 0, late = 0, ooo = 0, gated = 0, nf = 0, unknown = 0, updates = 0, failed = 0, bywire = 0;
    std::string problem, silence;
    long silent = 0;
    for (auto& [id, v] : twins) {
      // Sensors that stopped while others go on: the filter predicts on without them.
      std::set<int> now;
      for (const auto& s : v.engine->silent_sensors()) {
        now.insert(s.sensor);
        if (v.ended) continue;
        ++silent;
        const std::string& name = cfg.sensors[static_cast<std::size_t>(s.sensor)].spec.name;
        char buf[200];
        if (s.last_ns == INT64_MIN)
          std::snprintf(buf, sizeof buf, "%s: sensor '%s' has sent nothing", v.vehicle.c_str(), name.c_str());
        else
          std::snprintf(buf, sizeof buf, "%s: sensor '%s' silent for %.3f s of source time", v.vehicle.c_str(), name.c_str(),
                        1e-9 * static_cast<double>(v.engine->last_applied_ns() - s.last_ns));
        silence += (silence.empty() ? "" : "; ") + std::string(buf);
      }
      for (int k : now)
        if (!v.silent.count(k) && !v.ended)
          spdlog::warn("vehicle '{}': sensor '{}' silent (channel {}); the twin predicts on without it", v.vehicle,
                       cfg.sensors[static_cast<std::size_t>(k)].spec.name, cfg.sensors[static_cast<std::size_t>(k)].channel);
      for (int k : v.silent)
        if (!now.count(k)) spdlog::info("vehicle '{}': sensor '{}' resumed", v.vehicle, cfg.sensors[static_cast<std::size_t>(k)].spec.name);
      v.silent = std::move(now);
      const auto& rc = v.engine->reorder_counts();
      const auto& ec = v.engine->counts();
      const auto& fc = v.engine->filter().counts();
      sensors += rc.received;
      late += rc.late;
      ooo += rc.out_of_order;
      gated += fc.gated;
      nf += fc.not_finite;
      unknown += ec.unknown_channel;
      updates += ec.updates;
      failed += ec.prediction_failed + fc.failed;
      bywire += v.bywire_samples;
      if (!v.engine->last_problem().empty()) problem = v.vehicle + ": " + v.engine->last_problem();
      if (!v.engine->filter().last_problem().empty()) problem = v.vehicle + ": " + v.engine->filter().last_problem();
    }
    snap.sensors = sensors, snap.late = late, snap.out_of_order = ooo, snap.gated = gated, snap.not_finite = nf;
    snap.unknown = unknown, snap.updates = updates, snap.failed = failed, snap.bywire = bywire;
    snap.problem = problem;
    snap.silence = silence;
    snap.silent = silent;
    snap.vehicles = static_cast<long>(twins.size());
    const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
    snap.real_time_factor = wall > 0.0 ? source_advanced / wall : 0.0 / 0.0;
    snap.states = static_cast<long>(w_state.written_ok()), snap.innovations = static_cast<long>(w_innovation.written_ok());
    snap.dropped_pending = dropped_pending;
    // Latency percentiles over the last second of wall time (at the end: what is left).
    if (final || Clock::now() - percentiles_at >= std::chrono::seconds(1)) {
      {
        std::lock_guard latency_lock(latency_mutex);
        window_ms.swap(latencies_ms);
        latencies_ms.clear();
      }
      if (!window_ms.empty()) {
        std::sort(window_ms.begin(), window_ms.end());
        snap.latency_p50_ms = window_ms[window_ms.size() / 2];
        snap.latency_p99_ms = window_ms[std::min(window_ms.size() - 1, window_ms.size() * 99 / 100)];
        percentiles_at = Clock::now();
      }
    }
  };

  const auto end_session = [&](VehicleTwin& v, const std::string& why) {
    if (v.ended) return;
    advance(v, /*flush=*/true);
    // The session's last estimate goes out even where the state rate skipped its update.
    if (v.last_update_ns != INT64_MIN && v.last_update_ns != v.last_state_ns) {
      evaluate_outputs(v);
      publish_state(v, v.last_update_ns, /*timed=*/false);
      v.last_state_ns = v.last_update_ns;
    }
    v.ended = true;
    const auto& ec = v.engine->counts();
    const auto& rc = v.engine->reorder_counts();
    spdlog::info("session '{}' of vehicle '{}' ended ({}): {} updates, {} readings applied, {} late, {} out of order, {} gated",
                 v.session, v.vehicle, why, ec.updates, ec.applied, rc.late, rc.out_of_order, v.engine->filter().counts().gated);
  };

  // Resolves a vehicle's catalog into a new engine (a new session ends the old one).
  const auto on_catalog = [&](const twin::msg::Catalog& c) -> bool {
    const std::string vehicle(c.vehicle_id()), session(c.header().session_id());
    if (!o.vehicle.empty() && vehicle != o.vehicle) return false;
    auto it = twins.find(vehicle);
    if (it != twins.end() && it->second.session == session) return false;  // (the latched one again)
    if (it != twins.end()) end_session(it->second, "a new session began");
    VehicleTwin v;
    v.vehicle = vehicle;
    v.session = session;
    v.engine = std::make_unique<TwinEngine>(model, cfg, eo);
    std::map<std::uint32_t, std::string> names, roles;
    for (const auto& ch : c.channels()) {
      names[ch.channel_id()] = ch.name();
      if (ch.bywire_role().size() > 0) roles[ch.channel_id()] = ch.bywire_role();
    }
    v.engine->set_channels(names, session, roles);
    v.outputs = std::make_unique<observer::StateOutputs>(v.engine->model(), cfg.chassis, cfg.output_select);
    if (!o.out.empty()) v.csv = std::make_unique<EstimateCsv>(o.out, v.engine->filter(), cfg, v.outputs.get());
    spdlog::info("vehicle '{}', session '{}': {} channels, filter {}", vehicle, session, names.size(), v.engine->filter().name());
    twins[vehicle] = std::move(v);
    return true;
  };
  const auto on_batch = [&](VehicleTwin& v, const twin::msg::SensorBatch& b) {
    const auto& times = b.sample_times_ns();
    const auto& values = b.values();
    for (std::size_t k = 0; k < values.size(); ++k) {
      const std::int64_t t = !times.empty() ? times[k]
                                            : b.first_time_ns() + (static_cast<std::int64_t>(k) * b.sample_period_ps() + 500) / 1000;
      v.engine->add(b.channel_id(), t, values[k]);
    }
    v.last_data = Clock::now();
  };

  // The inputs, as they arrive, off the readers on the receiver's thread (input_receiver.hpp).
  InputReceiver receiver(r_catalog, r_sensors, r_bywire, r_health, kQueuedInputs);
  receiver_ptr = &receiver;
  std::vector<InputReceiver::Item> items;
  int status = 0;
  std::vector<std::string> ended;  // vehicles whose producer reported the end ("": all)
  std::set<std::string> finished_early;  // vehicles whose producer finished before their catalog came
  const auto on_item = [&](const InputReceiver::Item& item) {
    if (const auto* c = std::get_if<twin::msg::Catalog>(&item.msg)) {
      if (!on_catalog(*c)) return;
      auto p = pending.find(std::string(c->vehicle_id()));
      if (p == pending.end()) return;
      for (const auto& b : p->second)
        if (std::string(b.header().session_id()) == std::string(c->header().session_id())) on_batch(twins[p->first], b);
      pending.erase(p);
    } else if (const auto* b = std::get_if<twin::msg::SensorBatch>(&item.msg)) {
      if (!first_arrival) first_arrival = item.arrival;
      newest_arrival = item.arrival;
      filter_at_arrival = item.filter_seconds;
      outputs_at_arrival = item.output_seconds;
      const std::string vehicle(b->vehicle_id());
      if (!o.vehicle.empty() && vehicle != o.vehicle) return;
      auto it = twins.find(vehicle);
      if (it == twins.end() || it->second.session != std::string(b->header().session_id())) {
        auto& q = pending[vehicle];
        if (q.size() < kPendingBatches) q.push_back(*b);
        else ++dropped_pending;
        return;
      }
      on_batch(it->second, *b);
    } else if (const auto* c = std::get_if<twin::msg::ByWireCommand>(&item.msg)) {
      auto it = twins.find(std::string(c->vehicle_id()));
      if (it == twins.end()) return;
      VehicleTwin& v = it->second;
      ingest::ByWireSample s;
      s.time_ns = c->header().source_time_ns();
      s.present = c->present();
      s.steering_angle_rad = c->steering_angle_rad();
      s.throttle = c->throttle();
      s.brake_pressure_pa = c->brake_pressure_pa();
      s.speed_command_mps = c->speed_command_mps();
      v.engine->add_bywire(s);
      ++v.bywire_samples;
      v.last_data = Clock::now();
    } else if (const auto* h = std::get_if<twin::msg::Health>(&item.msg)) {
      if (std::string(h->service()).rfind("twin-ingest", 0) != 0) return;
      if (h->status() == twin::msg::HEALTH_FINISHED || h->status() == twin::msg::HEALTH_FAILED) ended.push_back(std::string(h->vehicle_id()));
    }
  };

  try {
    std::size_t n = 0;
    while (!stop()) {
      // (Waits up to 1 ms for the first input when the last pass had none.)
      items.clear();
      n = receiver.take(items, std::chrono::microseconds(n == 0 ? 1000 : 0));
      backlog = n > kBacklogItems;
      for (const auto& item : items) on_item(item);
      for (auto& [id, v] : twins)
        if (!v.ended) advance(v, false);
      if (!ended.empty()) {
        for (const auto& e : ended) {
          bool known = false;
          for (auto& [id, v] : twins)
            if (e.empty() || e == id) end_session(v, "the producer finished"), known = true;
          // (A producer that finished before its catalog reached us, a twin that joined
          // late: the session ends once the catalog comes and the waiting batches are in.)
          if (!known && pending.count(e)) finished_early.insert(e);
        }
        ended.clear();
      }
      for (auto it = finished_early.begin(); it != finished_early.end();) {
        const auto v = twins.find(*it);
        if (v == twins.end()) {
          ++it;
          continue;
        }
        end_session(v->second, "the producer finished");
        it = finished_early.erase(it);
      }
      if (o.idle_timeout_s > 0)
        for (auto& [id, v] : twins)
          if (!v.ended && std::chrono::duration<double>(Clock::now() - v.last_data).count() > o.idle_timeout_s)
            end_session(v, "idle timeout");
      refresh_snapshot(false);
      bool all_ended = !twins.empty();
      for (const auto& [id, v] : twins) all_ended = all_ended && v.ended;
      if (o.exit_on_end && all_ended) break;
      if (o.duration_s > 0 && std::chrono::duration<double>(Clock::now() - wall_start).count() >= o.duration_s) break;
    }
    for (auto& [id, v] : twins) end_session(v, stop() ? "stopped" : "duration reached");
    w_state.flush();
    w_innovation.flush();
    refresh_snapshot(true);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    status = 1;
  }
  w_state.flush();
  w_innovation.flush();
  for (auto* w : {w_state.get(), w_innovation.get()}) w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  if (!o.summary_json.empty()) {
    // The whole run: counts (as the last health report), real-time factor, latencies.
    const auto percentiles = [](std::vector<double> v) {
      nlohmann::json j;
      if (v.empty()) return j;
      std::sort(v.begin(), v.end());
      j["p50"] = v[v.size() / 2];
      j["p99"] = v[std::min(v.size() - 1, v.size() * 99 / 100)];
      j["max"] = v.back();
      j["samples"] = v.size();
      return j;
    };
    nlohmann::json j;
    {
      std::lock_guard lock(snapshot_mutex);
      j["sensor_samples"] = snap.sensors;
      j["updates"] = snap.updates;
      j["late"] = snap.late;
      j["out_of_order"] = snap.out_of_order;
      j["gated"] = snap.gated;
      j["not_finite"] = snap.not_finite;
      j["unused"] = snap.unknown;
      j["dropped"] = snap.dropped_pending;
      j["states_published"] = snap.states;
      j["state_rate_hz"] = state_rate_hz;  // (0: every update)
      j["innovations_published"] = snap.innovations;
      j["vehicles"] = snap.vehicles;
      j["real_time_factor"] = snap.real_time_factor;
    }
    j["wall_s"] = std::chrono::duration<double>(Clock::now() - wall_start).count();
    // From the first sensor batch's arrival to here: the session's share of wall_s.
    j["session_wall_s"] = first_arrival ? std::chrono::duration<double>(Clock::now() - *first_arrival).count() : 0.0;
    j["source_s"] = source_advanced;
    j["filter_s"] = filter_total();
    // The engine thread's CPU time over the run (this thread): against wall_s, whether the
    // engine was short of CPU or short of input.
    timespec cpu{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu);
    j["engine_cpu_s"] = static_cast<double>(cpu.tv_sec) + 1e-9 * static_cast<double>(cpu.tv_nsec);
    std::lock_guard latency_lock(latency_mutex);
    j["latency_ms"] = percentiles(run_latency_ms);
    j["latency_beyond_filter_ms"] = percentiles(run_overhead_ms);
    // ... and less the named outputs' (their values and standard deviations) too: what
    // the service adds (queueing, publishing, the CSV).
    j["latency_beyond_compute_ms"] = percentiles(run_service_ms);
    j["outputs_s"] = output_seconds;
    std::ofstream f(o.summary_json);
    f << j.dump(2) << "\n";
    if (!f) spdlog::error("{}: could not write the summary", o.summary_json);
  }
  health.finish(status ? dds::HealthState::failed : dds::HealthState::finished, status ? "failed" : "observer stopped");
  return status;
}

}  // namespace twin::services
