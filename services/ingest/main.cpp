// twin-ingest: a session (files of a manifest, or an MCAP recording) onto DDS.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "services/common/node.hpp"
#include "services/common/logging.hpp"
#include "services/common/shutdown.hpp"
#include "services/ingest/ingest_service.hpp"

int main(int argc, char** argv) {
  twin::services::IngestOptions options;
  options.node.service_name = "twin-ingest";
  std::string log_level;
  CLI::App app{
      "twin-ingest: publishes a recorded or live session on the twin's DDS topics (twin/catalog, twin/sensors,\n"
      "twin/bywire, twin/health), keeping every sample's source timestamp. From a session manifest it reads the\n"
      "source files (CSV, MATLAB .mat, MCAP JSON, live UDP or pipe) and converts to SI; with --from it replays an\n"
      "MCAP recording of twin-record byte for byte.\n\n"
      "Examples:\n"
      "  twin-ingest tests/data/f1tenth/DS1.yaml --speed realtime\n"
      "  twin-ingest tests/data/f1tenth/DS1.yaml --speed max --wait-subscribers 1\n"
      "  twin-ingest --from ds1.mcap --speed 10x\n"};
  app.add_option("manifest", options.manifest, "session manifest (YAML, see docs/session-format.md)");
  app.add_option("--from", options.from_mcap, "replay this MCAP recording instead of a manifest");
  app.add_option("--speed", options.speed,
                 "max (as fast as the reliable subscribers take it), realtime, or a factor such as 10x")
      ->capture_default_str();
  app.add_option("--wait-subscribers", options.wait_subscribers,
                 "wait until every data topic has this many readers before publishing")
      ->capture_default_str();
  app.add_option("--wait-timeout", options.wait_timeout_s, "seconds to wait for them")->capture_default_str();
  app.add_option("--topics", options.topics, "replay: topics to publish (default: all recorded but twin/health)")
      ->delimiter(',');
  app.add_option("--summary-json", options.summary_json, "also write the summary as JSON to this file");
  twin::dds::add_node_options(app, options.node);
  twin::dds::add_log_option(app, log_level);
  app.footer("Exit status: 0 done, 1 failure, 2 bad input, 3 no subscribers within --wait-timeout.");
  CLI11_PARSE(app, argc, argv);

  if (options.manifest.empty() == options.from_mcap.empty()) {
    std::fprintf(stderr, "twin-ingest: give either a manifest or --from FILE.mcap (see --help)\n");
    return 2;
  }
  twin::dds::setup_logging("twin-ingest", log_level);
  twin::dds::Shutdown::install();
  int status = 1;
  try {
    status = options.from_mcap.empty() ? twin::services::run_session(options) : twin::services::run_replay(options);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
  }
  twin::dds::exit_process(status);
}
