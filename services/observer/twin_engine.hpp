#pragma once
// One vehicle's twin, apart from the transport: the model and its observer fed samples in
// whatever order they arrive. Sensor samples go through a reorder window and are applied
// in source time, those of one time together (one filter update); by-wire samples set the
// model's inputs (held or interpolated between samples). twin-observer runs one engine per
// vehicle over DDS; tests run it in-process.
//
// The session's clock: a session that counts from 0 keeps its times; one in ns since the
// epoch counts from its first sensor sample, as twinctl estimate does, so the two agree.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ingest/session.hpp"
#include "services/observer/live_inputs.hpp"
#include "services/observer/reorder_buffer.hpp"
#include "twin/observer/config.hpp"
#include "twin/road/surface.hpp"
#include "twin/observer/filter.hpp"

namespace twin::services {

// The filter's model: the model file with the observer file's changes (model_changes,
// filter.independent), then the caller's --set overrides.
// The changes to the model file the filter's model takes: the observer file's, then the
// caller's (--set).
std::vector<std::string> filter_model_overrides(const std::vector<std::string>& overrides, const observer::ObserverConfig& cfg);
// terrain: the road of a model file whose road is {type: terrain} (models::load_model).
std::shared_ptr<const mbs::Model> load_filter_model(const std::string& path, const std::vector<std::string>& overrides,
                                                     const observer::ObserverConfig& cfg,
                                                     std::shared_ptr<const road::Surface> terrain = nullptr);

struct EngineOptions {
  double reorder_window_s = 0.05;  // a sample waits for samples this much newer
  // A sensor with no sample applied for this long (source time) while others go on is
  // silent: the filter predicts on without it (its uncertainty grows), and health says so.
  // Readings wait for the model's inputs of their time, unless an input's samples stopped
  // this long before the newest reading, and none of them has arrived for this long of
  // wall time either (then it is held and no longer waited for). Both: in a replay at full
  // speed source time runs hundreds of times faster than the wall, and a command stream a
  // few milliseconds behind the sensors is seconds of source time behind.
  double silence_s = 0.5;
  // The wall clock of the arrivals (tests give their own).
  std::function<std::chrono::steady_clock::time_point()> clock = [] { return std::chrono::steady_clock::now(); };
  InputHold inputs = InputHold::linear;
  std::string filter;  // "": the observer file's kind
  bool force_estimation = false;  // or the observer file's
};

// One filter update: the sensors' readings of one source time.
struct EngineUpdate {
  std::int64_t t_ns = 0;
  double t = 0.0;                 // s on the session's clock
  std::vector<observer::Measurement> readings;  // sensor index (the observer file's order), value
  observer::UpdateOutcome outcome;  // innovations of the finite readings, in order
};

struct EngineCounts {
  long applied = 0;          // readings given to the filter
  long updates = 0;          // filter updates (source times)
  long unknown_channel = 0;  // samples of channels no sensor or input reads
  long prediction_failed = 0;  // predictions that did not converge (their readings skipped)
  long bywire = 0;           // by-wire commands that set a model input
  double filter_seconds = 0.0;  // wall time in the filter's predictions and corrections
};

class TwinEngine {
 public:
  TwinEngine(std::shared_ptr<const mbs::Model> model, const observer::ObserverConfig& cfg, const EngineOptions& o);
  // The session's channels (a catalog: id -> name, and the by-wire role of those that have
  // one): the sensors' and inputs' channels resolved by name. An input's channel that
  // carries a by-wire role (steering_angle, throttle, brake_pressure, speed_command) comes
  // as by-wire commands (add_bywire), any other as samples (add). Throws
  // std::invalid_argument naming the channel a sensor or input reads and the session lacks.
  void set_channels(const std::map<std::uint32_t, std::string>& names, const std::string& session,
                    const std::map<std::uint32_t, std::string>& bywire_roles = {});
  // A sample of a channel: a sensor's goes to the reorder buffer (false: late, dropped),
  // an input's to the inputs; others are counted and ignored.
  bool add(std::uint32_t channel, std::int64_t t_ns, double value);
  // A by-wire command for model input i (SI units).
  void add_input(int input, std::int64_t t_ns, double value_si);
  // A by-wire command: each present field whose role drives an input (set_channels).
  void add_bywire(const ingest::ByWireSample& c);
  // Applies the samples the window has closed on (every one with flush); on_update is
  // called after each filter update. Returns the updates made.
  int advance(bool flush, const std::function<void(const EngineUpdate&)>& on_update = {});

  const observer::Filter& filter() const { return *filter_; }
  // (Non-const for the standard deviations of its state and outputs, which cache R.)
  observer::Filter& filter() { return *filter_; }
  const mbs::Model& model() const { return *model_; }
  const observer::ObserverConfig& config() const { return cfg_; }
  bool started() const { return started_; }
  std::int64_t origin_ns() const { return origin_ns_; }
  const ReorderCounts& reorder_counts() const { return buffer_.counts(); }
  const EngineCounts& counts() const { return counts_; }
  // Sensors silent now (no sample applied for silence_s of source time before the newest
  // applied one), with the source time of their last sample (INT64_MIN: never had one).
  struct Silence {
    int sensor;
    std::int64_t last_ns;
  };
  std::vector<Silence> silent_sensors() const;
  std::int64_t last_applied_ns() const { return last_applied_ns_; }
  // The model's inputs as the filter sees them (for an open-loop run beside it).
  const LiveInputs& inputs() const { return inputs_; }
  // The catalog channel a sensor (its index in the observer file) reads (set_channels).
  std::uint32_t channel_of(int sensor) const { return channel_of_sensor_.at(static_cast<std::size_t>(sensor)); }
  const std::string& last_problem() const { return problem_; }
  // The state the filter started from, once started: the model's initial state (settled for
  // the observer file's filter.settle at the first inputs) at the first sample's time. (A
  // twin that joins a session late, or restarts, starts where the stream is, and the
  // filter brings it to the vehicle's state.)
  const mbs::Data& initial_state() const { return *initial_; }

 private:
  void settle(mbs::Data& d, double t0) const;
  std::shared_ptr<const mbs::Model> model_;
  observer::ObserverConfig cfg_;
  std::unique_ptr<observer::Filter> filter_;
  LiveInputs inputs_;
  ReorderBuffer buffer_;
  std::map<std::uint32_t, int> sensor_of_, input_of_;  // channel -> sensor / model input
  std::vector<std::uint32_t> channel_of_sensor_;       // sensor -> its channel
  std::vector<std::pair<std::uint32_t, int>> role_input_;  // by-wire field bit -> model input
  bool started_ = false;
  std::int64_t origin_ns_ = 0;
  EngineCounts counts_;
  std::vector<TimedSample> ready_;
  EngineUpdate update_;
  std::string problem_;
  std::unique_ptr<mbs::Data> initial_;
  std::vector<std::int64_t> sensor_last_ns_;  // per sensor: its last applied sample
  std::int64_t last_applied_ns_ = INT64_MIN, silence_ns_ = 0;
  std::function<std::chrono::steady_clock::time_point()> clock_;
  std::vector<std::chrono::steady_clock::time_point> input_arrival_;  // per model input, its last sample's
};

}  // namespace twin::services
