#pragma once
// The observer configuration file (YAML, `format: twin-observer/1`, docs/observers.md):
// which filter, its noises, which session channels feed which sensor models, and which
// channels carry the truth (synthetic sessions). One file serves `twinctl estimate`,
// `twinctl observer-session` (which generates a session for it) and, later, the twin
// service. Errors are std::invalid_argument whose message starts "FILE:LINE: " and names
// the key.
#include <map>
#include <string>
#include <vector>

#include "twin/observer/filter.hpp"
#include "twin/observer/sensor.hpp"

namespace twin::observer {

inline constexpr const char* kObserverFormat = "twin-observer/1";

struct ObserverSensor {
  SensorSpec spec;
  std::string channel;  // the session channel it reads
};

struct TruthChannels {
  std::string coordinate;  // a coordinate of the model
  std::string position, velocity;  // session channels ("" : none)
};

// A model input (by-wire steer, throttle, brake, ...) driven by a session channel: its
// samples, converted from the channel's SI unit to the input's declared unit, linearly
// interpolated between samples and held after the last.
struct InputChannel {
  std::string input;    // an input of the model
  std::string channel;  // the session channel
};

struct ObserverConfig {
  std::string source;  // the file, for messages
  FilterKind kind = FilterKind::error_ekf;
  double dt = 0.0;  // s; 0: the model's solver dt
  double acceleration_psd = 1.0;
  std::map<std::string, double> acceleration_psd_of;  // by coordinate (FilterOptions)
  double gate = 0.0;
  bool force_estimation = false;
  double force_psd = 1e3;
  // Changes to the filter's model file, as `twinctl --set PATH=VALUE` writes them (say, an
  // angle coordinate for a wheel's spin that the model itself does without), applied
  // before `independent`.
  std::vector<std::string> model_changes;
  // The model's independent coordinates for the filter's state (solver.independent of the
  // model file; empty: the model's own choice).
  std::vector<std::string> independent;
  FilterOptions::Transition transition = FilterOptions::Transition::constant_velocity;  // errorEKF
  double transition_interval = FilterOptions{}.transition_interval;  // s
  // s: the model runs this long at the session's first inputs before the filter starts,
  // so that it starts at rest on its springs and tires (0: from the model file's initial
  // state as it is).
  double settle = 0.0;
  double step_tolerance = FilterOptions{}.step_tolerance, step_acceleration_tolerance = FilterOptions{}.step_acceleration_tolerance;
  // matrix_r: the state in independent coordinates (every filter); penalty: in dependent
  // coordinates (UKF, SSUKF).
  mbs::Formulation formulation = mbs::Formulation::matrix_r;
  // Standard deviations of the initial estimate, per independent coordinate.
  double sigma_position = 0.1, sigma_velocity = 0.1, sigma_acceleration = 10.0;
  std::vector<ObserverSensor> sensors;
  std::vector<TruthChannels> truth;
  std::vector<InputChannel> inputs;
  // The body whose velocities, angular rates and sideslip the estimate reports
  // (ChassisStates; "": none).
  std::string chassis;
  // How often, in source time, the standard deviations of the state's named outputs
  // (StateOutputs: tire forces, travel, ...) are computed again (Hz; 0: at every state).
  // Each costs 2n + 1 evaluations of every output, n the filter's state coordinates; the
  // covariance moves far slower than a 1 kHz update rate.
  double output_std_rate = 100.0;
  // Which of them twin/state carries: names or shell patterns (tire_*.Fz); empty: all.
  std::vector<std::string> output_select;
  // How often the twin publishes twin/state, in Hz of source time (0: at every update;
  // twin-observer --state-rate overrides). A 1 kHz IMU's updates need not each be a
  // published state: dashboards draw at tens of Hz, and a state is 6 kB on the car.
  double state_rate = 0.0;
};

// The filter options of the file for a model: matrix-R with the model's solver settings,
// the file's step (else the model's solver dt), noises, gate, force estimation and
// transition. (Inputs are the caller's: they come from the session.)
FilterOptions filter_options(const ObserverConfig& c, const mbs::Model& m);
// The changes the file makes to the filter's model file, as `twinctl --set` would write
// them: model_changes, then solver.independent from filter.independent; empty when none.
std::vector<std::string> model_overrides(const ObserverConfig& c);
// The sensor specs of the file, in its order.
std::vector<SensorSpec> sensor_specs(const ObserverConfig& c);
// The session channel of each model input, in the model's order: the file's (inputs:),
// else bywire.<input>.
std::vector<std::string> input_channels(const ObserverConfig& c, const mbs::Model& m);

ObserverConfig load_observer_config(const std::string& path);
ObserverConfig parse_observer_config(const std::string& yaml_text, const std::string& source_name);

}  // namespace twin::observer
