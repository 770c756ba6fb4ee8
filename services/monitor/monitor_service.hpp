#pragma once
// twin-monitor: ISO 2631-1 comfort and model-validation metrics, live, from twin/sensors
// (with twin/catalog) and twin/state, published on twin/metrics/comfort and
// twin/metrics/validation every publish period of source time, with a final summary
// (final_summary = true) when the session ends. docs/monitor.md.
#include <string>

#include "services/common/node.hpp"

namespace twin::services {

struct MonitorOptions {
  std::string config;        // monitor config (YAML), "" : defaults
  std::string summary_json;  // write the final summaries (JSON array) to this file
  bool exit_on_end = false;  // exit once a session has ended and none is active
  double idle_timeout_s = -1;  // overrides the config when >= 0
  double duration_s = 0;     // stop after this much wall time (0: until stopped)
  dds::NodeOptions node;
};

// Exit codes: 0 done, 1 runtime failure, 2 bad input (config file).
int run_monitor(const MonitorOptions& options);

}  // namespace twin::services
