// twin-monitor: live ride comfort (ISO 2631-1) and model validation metrics over DDS.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "services/common/node.hpp"
#include "services/common/logging.hpp"
#include "services/common/shutdown.hpp"
#include "services/monitor/monitor_service.hpp"

int main(int argc, char** argv) {
  twin::services::MonitorOptions options;
  options.node.service_name = "twin-monitor";
  std::string log_level;
  CLI::App app{
      "twin-monitor: computes ISO 2631-1 ride comfort of every acceleration channel of twin/sensors (weighting\n"
      "chosen from the twin/catalog metadata: quantity, location, axis, rate; or from --config) and validation\n"
      "metrics of measured channels against model signals (twin/state outputs or other channels), on source time.\n"
      "Publishes twin/metrics/comfort and twin/metrics/validation once per second of source time and a final\n"
      "summary (final_summary = true) when the session ends: when the twin-ingest that published it reports\n"
      "FINISHED or FAILED on twin/health, when a new session of the vehicle begins, after --idle-timeout\n"
      "seconds without data, or on SIGINT/SIGTERM. See docs/monitor.md.\n\n"
      "Examples:\n"
      "  twin-monitor\n"
      "  twin-monitor --config examples/monitor/monitor.yaml --exit-on-end --summary-json summary.json\n"};
  app.add_option("--config", options.config, "monitor config (YAML, see docs/monitor.md)");
  app.add_option("--summary-json", options.summary_json,
                 "write the final summaries of the sessions (a JSON array) to this file");
  app.add_flag("--exit-on-end", options.exit_on_end, "exit once a session has ended and no other is active");
  app.add_option("--idle-timeout", options.idle_timeout_s,
                 "wall seconds without data that end a session (0: never; default: the config's, 30)");
  app.add_option("--duration", options.duration_s, "stop after this many wall seconds (0: until stopped)");
  twin::dds::add_node_options(app, options.node);
  twin::dds::add_log_option(app, log_level);
  app.footer("Exit status: 0 done, 1 failure, 2 bad input (config).");
  CLI11_PARSE(app, argc, argv);

  twin::dds::setup_logging("twin-monitor", log_level);
  twin::dds::Shutdown::install();
  int status = 1;
  try {
    status = twin::services::run_monitor(options);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
  }
  twin::dds::exit_process(status);
}
