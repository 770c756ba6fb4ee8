#pragma once
// The monitor without DDS: sessions (one per vehicle) built from a catalog, fed sensor
// batches and estimated states in source time, producing running comfort and validation
// metrics every publish period of source time and a final summary when told the session
// ended. twin-monitor (run_monitor.cpp) converts the wire samples into these views and
// publishes what it takes out; the unit tests drive it directly.
//
// Per channel (docs/monitor.md): NaN/Inf samples are counted and skipped (the rest of
// the batch is kept); a jump in time larger than 1.5 sample periods is a gap, counted
// with the samples it lacks, and the filter runs on across it; a sensor sequence jump is
// counted as missing batches; a channel whose rate is too low for its weighting, or that
// cannot be weighted, is refused once (logged, counted, listed in health and summary).
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/monitor/channel_metrics.hpp"
#include "services/monitor/monitor_config.hpp"

namespace twin::monitor {

struct CatalogChannel : ChannelMeta {
  std::uint32_t id = 0;
  std::string bywire_role;
};

struct SessionCatalog {
  std::string vehicle_id, session_id;
  std::int64_t start_ns = 0;  // session start (source time)
  std::vector<CatalogChannel> channels;
};

// One SensorBatch (idl/sensors.idl), viewed.
struct BatchView {
  std::string vehicle_id, session_id;
  std::uint64_t sequence = 0;
  std::uint32_t channel = 0;
  std::uint64_t first_index = 0;
  std::int64_t first_time_ns = 0;
  std::int64_t period_ps = 0;               // > 0: uniform; 0: times_ns
  std::span<const std::int64_t> times_ns;
  std::span<const double> values;
};

// One EstimatedState (idl/state.idl): a value by output or coordinate name.
struct StateView {
  std::string vehicle_id, session_id;
  std::int64_t time_ns = 0;
  // Value and SI unit of the named output or coordinate; nullopt when it has none.
  std::function<std::optional<std::pair<double, std::string>>(const std::string&)> lookup;
};

struct ComfortReport {
  std::string vehicle_id, session_id, channel;
  std::int64_t from_ns = 0, to_ns = 0;
  ComfortSetup setup;
  metrics::ComfortMetrics metrics;
  double vector_sum = 0.0 / 0.0;  // of the channel's point when x, y and z are known
  double valid_up_to_hz = 0.0;
  double weighting_rate_hz = 0.0;   // the channel's rate / decimation
  std::size_t decimation = 1;
  std::uint64_t nan_skipped = 0, gaps = 0;
  bool final_summary = false;
};

struct ValidationReport {
  std::string vehicle_id, session_id, channel, model_signal;
  std::int64_t from_ns = 0, to_ns = 0;
  metrics::ValidationMetrics metrics;
  bool final_summary = false;
  std::size_t outside_model = 0;  // measured instants beyond a live twin's states, left out
};

struct EngineCounters {
  std::uint64_t batches = 0, samples = 0, nan_skipped = 0, gaps = 0, gap_samples = 0;
  std::uint64_t missing_batches = 0;      // sensor sequence gaps
  std::uint64_t refused_samples = 0;      // samples of refused or unknown channels
  std::uint64_t states = 0;
  std::uint64_t comfort_reports = 0, validation_reports = 0;
  std::uint64_t sessions_finished = 0;
  std::vector<std::string> refused;       // "channel: reason", once each
};

class MonitorEngine {
 public:
  enum class Level { info, warn };
  using Logger = std::function<void(Level, const std::string&)>;

  MonitorEngine(MonitorConfig config, Logger log);
  ~MonitorEngine();

  // A catalog starts a session for its vehicle (a different session id ends the one
  // before, with its final summary). Batches that came before their catalog are kept
  // (up to 100000 per vehicle) and fed once it arrives.
  void on_catalog(const SessionCatalog& catalog);
  void on_batch(const BatchView& batch);
  void on_state(const StateView& state);

  // Ends the session of a vehicle ("": every session) with its final summary.
  void finish(const std::string& vehicle_id, const std::string& reason);
  // Ends sessions without data for config.idle_timeout_s of wall time (0: never).
  void finish_idle(std::chrono::steady_clock::time_point now);

  std::vector<ComfortReport> take_comfort();
  std::vector<ValidationReport> take_validation();
  std::vector<nlohmann::json> take_summaries();  // one per finished session

  EngineCounters counters() const;
  std::size_t active_sessions() const { return sessions_.size(); }
  const MonitorConfig& config() const { return config_; }

 private:
  struct Session;
  void tick(Session& s, bool final_summary);
  void end_session(Session& s, const std::string& reason);
  // t += what session s counted (its counters and its channels' gaps).
  static void add_counts(EngineCounters& t, const Session& s);
  void feed(Session& s, const BatchView& b);

  MonitorConfig config_;
  Logger log_;
  std::map<std::string, std::unique_ptr<Session>> sessions_;  // by vehicle
  struct Pending {
    BatchView view;
    std::vector<std::int64_t> times;
    std::vector<double> values;
  };
  std::map<std::string, std::deque<Pending>> pending_;  // batches before their catalog, by vehicle
  std::vector<ComfortReport> comfort_out_;
  std::vector<ValidationReport> validation_out_;
  std::vector<nlohmann::json> summaries_;
  EngineCounters totals_;
};

}  // namespace twin::monitor
