#pragma once
// twinctl comfort and twinctl validate: the offline side of twin-monitor (the same
// code path, services/monitor/channel_metrics.hpp), with report figures (twin/plot).
#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace twin::services {

struct ComfortCommandOptions {
  std::string file, column;
  std::string weighting, location, posture, assessment, axis;
  double fs = 0;                            // 0: from the file
  std::optional<double> from_s, to_s;       // s from the first sample
  double lowpass_hz = 0;                    // 0: none
  bool zero_phase = false;                  // low-pass without delay (offline only)
  bool remove_mean = false;
  bool keep_start_transient = false;        // no settle_offset
  bool no_decimate = false;                 // weight at the channel's own rate
  double tau_s = 1.0;
  std::string plot, json;
  std::string unit, time_column, time_unit = "s", topic;
};

struct ValidateCommandOptions {
  std::string measured, model;
  std::string column;
  std::vector<std::string> pairs;           // MEAS=MODEL
  std::optional<double> from_s, to_s;       // s from the measured first sample
  std::string normaliser = "range";
  bool convert_units = false;
  bool allow_gaps = false;  // measured samples irregular in time (metrics on their instants)
  std::string align = "source";             // source | start
  std::vector<std::string> runs;            // repeated measured runs
  std::string by = "time";                  // time | distance
  std::string speed_column;                 // distance: speed channel of every run and the model
  double step = 0;                          // grid step of the runs (0: from the data)
  double alpha = 0.05;
  std::string spectrum = "psd";             // psd | amplitude
  double resolution = 0;                    // Hz, 0: from the record
  std::string plot, json;
  std::string measured_unit, model_unit, time_column, time_unit = "s", topic;
};

// Exit status: 0 done, 2 bad input (message on stderr naming file, column, index), 1 other failure.
int run_comfort(const ComfortCommandOptions& options);
int run_validate(const ValidateCommandOptions& options);

void add_metrics_commands(CLI::App& app, int& exit_code);

}  // namespace twin::services
