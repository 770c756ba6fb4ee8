#pragma once
// The optional config file of twin-monitor (--config, YAML; docs/monitor.md, example in
// examples/monitor/monitor.yaml). Every key is checked; an error names the file, the
// line and the key (twin::ingest::InputError, as the session manifest does).
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "services/monitor/channel_metrics.hpp"

namespace twin::monitor {

struct ChannelConfig {
  std::string name;           // catalog channel name
  bool ignore = false;        // no comfort metrics for it
  ComfortOverride comfort;
  std::size_t line = 0;
};

// A measured channel paired with a model signal for validation. model: a catalog channel
// name, or "state:NAME": an output (EstimatedState.outputs[].name) or coordinate
// (coordinate_names) of twin/state.
struct PairConfig {
  std::string measured;
  std::string model;
  metrics::Normaliser normaliser = metrics::Normaliser::range;
  bool convert_units = false;  // compare g against m/s^2 in SI instead of refusing
  std::size_t line = 0;
};

struct MonitorConfig {
  std::filesystem::path path;            // "" when built from defaults
  double publish_period_s = 1.0;         // of source time
  double tau_s = 1.0;                    // running r.m.s. integration time
  double idle_timeout_s = 30.0;          // wall s without data ends a session (0: never)
  std::string assessment = "comfort";    // default for every channel
  bool all_accelerations = true;         // comfort for every acceleration channel of the catalog
  bool settle_offset = true;             // subtract each channel's first sample (ComfortSetup::settle_offset)
  bool decimate = true;                  // decimate high-rate channels before weighting (ComfortSetup::decimate)
  std::vector<ChannelConfig> channels;
  std::vector<PairConfig> pairs;

  const ChannelConfig* channel(const std::string& name) const;
  static MonitorConfig load(const std::filesystem::path& path);
  static MonitorConfig parse(const std::string& yaml_text, const std::filesystem::path& path_for_messages);
};

}  // namespace twin::monitor
