// twin-observer: the twin service. The model and its observer synchronized with the live
// stream over DDS; the estimated state for everyone else.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "services/common/cli_checks.hpp"
#include "services/common/node.hpp"
#include "services/common/logging.hpp"
#include "services/common/shutdown.hpp"
#include "services/observer/observer_service.hpp"

int main(int argc, char** argv) {
  twin::services::ObserverServiceOptions o;
  o.node.service_name = "twin-observer";
  std::string log_level;
  CLI::App app{
      "twin-observer: keeps a multibody model synchronized with a vehicle's stream through a state observer.\n"
      "Subscribes twin/catalog, twin/sensors and twin/bywire; puts the samples back in source time within a\n"
      "reorder window (older ones are counted late, not applied), drives the model's inputs from the by-wire\n"
      "commands and updates the observer at each measurement time. Publishes twin/state (coordinates,\n"
      "velocities and the named outputs: chassis states, tire forces and slips, suspension travel; each\n"
      "with its standard deviation), twin/innovation (per sensor) and twin/health.\n"
      "See docs/observer_service.md.\n\n"
      "Example:\n"
      "  twin-observer --model twin/models/bywire_car.yaml --observer examples/observers/bywire_car_imu_wheels.yaml \\\n"
      "      --exit-on-end --out estimate.csv\n"};
  app.add_option("--model", o.model, "model file (twin-model/1)")->required()->check(CLI::ExistingFile);
  app.add_option("--observer", o.observer, "observer file (twin-observer/1: filter, noises, sensors and their channels, inputs)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--set", o.overrides, "change the model file: PATH=VALUE (repeatable), as twinctl --set");
  app.add_option("--filter", o.filter, "errorekf, ekf, cdekf, ukf or ssukf (default: the observer file's)");
  app.add_option("--vehicle", o.vehicle, "the vehicle id to follow (default: every vehicle, a filter each)");
  app.add_option("--reorder-window", o.reorder_window_s, "s of source time a sample waits for older ones (default 0.05)")
      ->check(twin::services::finite_non_negative());
  app.add_option("--silence", o.silence_s, "s of source time without a sensor's samples, while others go on, after which health "
                 "reports it silent; and without a command (of source and of wall time), after which readings no longer wait "
                 "for it and it is held (default 0.5)")->check(CLI::PositiveNumber);
  app.add_option("--inputs", o.inputs, "by-wire inputs between samples: held or linear (default)")->check(CLI::IsMember({"held", "linear"}));
  app.add_option("--state-rate", o.state_rate_hz,
                 "twin/state per second of source time (0: every update; default: the observer file's outputs.state_rate, else 0)")
      ->check(twin::services::finite_non_negative());
  app.add_option("--out", o.out, "also write the estimate as CSV, the columns of twinctl estimate (one vehicle)");
  app.add_flag("--exit-on-end", o.exit_on_end, "exit once the session has ended (twin-ingest reports FINISHED or FAILED)");
  app.add_option("--terrain-timeout", o.terrain_timeout_s,
                 "a model whose road is {type: terrain}: wall seconds to wait for the whole road mesh on twin/terrain/mesh "
                 "(default 30)")
      ->check(CLI::PositiveNumber);
  app.add_option("--idle-timeout", o.idle_timeout_s, "wall seconds without data that end a session (0: never)")
      ->check(twin::services::finite_non_negative());
  app.add_option("--duration", o.duration_s, "stop after this many wall seconds (0: until stopped)")->check(twin::services::finite_non_negative());
  app.add_option("--summary-json", o.summary_json,
                 "at exit, write the counts, the real-time factor and the latency percentiles of the whole run (from a "
                 "sample's arrival to the state it released; and beyond the filter's own compute), and the engine "
                 "thread's CPU time against the session's wall time, to this file");
  twin::dds::add_node_options(app, o.node);
  twin::dds::add_log_option(app, log_level);
  app.footer("Exit status: 0 done, 1 failure, 2 bad input (model, observer file, a session it cannot read).");
  CLI11_PARSE(app, argc, argv);

  twin::dds::setup_logging("twin-observer", log_level);
  twin::dds::Shutdown::install();
  int status = 1;
  try {
    status = twin::services::run_observer_service(o);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
  }
  twin::dds::exit_process(status);
}
