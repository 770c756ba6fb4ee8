#pragma once
// twin-observer: the model and its observer kept synchronized with a vehicle's stream:
// twin/catalog, twin/sensors and twin/bywire in; twin/state, twin/innovation and
// twin/health out (docs/observer_service.md). One TwinEngine per vehicle and session.
#include <string>
#include <vector>

#include "services/common/node.hpp"

namespace twin::services {

struct ObserverServiceOptions {
  std::string model, observer;          // model file, observer file
  std::vector<std::string> overrides;   // --set PATH=VALUE on the model
  std::string filter;                   // "": the observer file's
  std::string vehicle;                  // "": every vehicle on the domain
  double reorder_window_s = 0.05;
  double silence_s = 0.5;  // source time without a sensor's sample that makes it silent
  std::string inputs = "linear";        // held | linear
  double state_rate_hz = -1.0;          // twin/state per second of source time (0: every update; < 0: the observer file's outputs.state_rate)
  std::string out;                      // the estimate as CSV (twinctl estimate's columns), "" : none
  bool exit_on_end = false;             // exit once the session(s) ended (twin-ingest FINISHED)
  double idle_timeout_s = 0.0;          // wall seconds without data that end a session (0: never)
  double terrain_timeout_s = 30.0;      // a model whose road is {type: terrain}: wall seconds to wait for it
  double duration_s = 0.0;              // stop after this much wall time (0: until stopped)
  std::string summary_json;             // at exit: counts, real-time factor, latency percentiles
  dds::NodeOptions node;
};

// Exit codes: 0 done, 1 runtime failure, 2 bad input (model, observer file, a session
// the observer file cannot read).
int run_observer_service(const ObserverServiceOptions& options);

}  // namespace twin::services
