// twin-record: the twin's topics to an MCAP file that Foxglove opens and twin-ingest replays.
#include <chrono>
#include <cstdio>
#include <fstream>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "services/common/node.hpp"
#include "services/common/health.hpp"
#include "services/common/logging.hpp"
#include "services/common/shutdown.hpp"
#include "services/record/recorder.hpp"

int main(int argc, char** argv) {
  twin::services::RecordOptions options;
  options.node.service_name = "twin-record";
  std::string log_level;
  CLI::App app{
      "twin-record: writes the twin's DDS topics to MCAP (schema encoding omgidl with the complete IDL, message\n"
      "encoding cdr, chunked and compressed, with message indexes and a summary). The file opens in Foxglove and\n"
      "replays with twin-ingest --from. SIGINT/SIGTERM close a valid file; after a crash, `twinctl mcap recover`\n"
      "gets back every finished chunk.\n\n"
      "Examples:\n"
      "  twin-record --out session.mcap\n"
      "  twin-record --out s.mcap --topics twin/sensors,twin/catalog --exit-on-end\n"};
  app.add_option("--out,-o", options.out, "MCAP file to write")->required();
  app.add_option("--topics", options.topics, "topics to record, comma separated (default: every twin/* topic)")
      ->delimiter(',');
  app.add_option("--compression", options.compression, "chunk compression: lz4 (fast, the default), zstd (3-5 % smaller on sensor data, 3x the CPU) or none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}))
      ->capture_default_str();
  app.add_option("--chunk-size", options.chunk_size, "uncompressed bytes per chunk")->capture_default_str();
  app.add_option("--duration", options.duration_s, "stop after this many seconds (0: until stopped)");
  app.add_flag("--exit-on-end", options.exit_on_end,
               "stop when every twin-ingest (and every service of --wait-for) seen on twin/health has finished its session");
  app.add_option("--wait-for", options.wait_for,
                 "the services whose end --exit-on-end waits for, as twin/health names them (default twin-ingest; the README's "
                 "main job adds twin-observer,twin-monitor, whose last states come after the producer's end)")
      ->delimiter(',');
  app.add_option("--summary-json", options.summary_json, "also write the summary as JSON to this file");
  twin::dds::add_node_options(app, options.node);
  twin::dds::add_log_option(app, log_level);
  CLI11_PARSE(app, argc, argv);

  twin::dds::setup_logging("twin-record", log_level);
  twin::dds::Shutdown::install();
  int status = 1;
  try {
    twin::dds::Node node(options.node);
    twin::services::Recorder recorder(options, node);
    twin::dds::HealthReporter health(node, "", "", [&] {
      twin::dds::HealthReport r;
      r.counters = recorder.counters();
      return r;
    });
    spdlog::info("recording to {} (domain {}, profile '{}')", options.out, node.domain(),
                 options.node.participant_profile);
    const auto start = std::chrono::steady_clock::now();
    auto last_flush = start;
    std::uint64_t flushes = 0;
    while (!twin::dds::Shutdown::wait_for(std::chrono::milliseconds(20))) {
      if (std::chrono::steady_clock::now() - last_flush >= std::chrono::seconds(1)) {
        recorder.flush();
        last_flush = std::chrono::steady_clock::now();
        if (++flushes % 10 == 0) {
          std::uint64_t n = 0, missing = 0;
          for (const auto& c : recorder.counters()) n += c.samples, missing += c.missing;
          spdlog::info("{} messages recorded, {} missing", n, missing);
        }
      }
      if (options.exit_on_end && recorder.producers_finished()) {
        spdlog::info("every producer finished its session");
        break;
      }
      if (options.duration_s > 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= options.duration_s) {
        break;
      }
    }
    const auto summary = recorder.finish();
    health.finish(twin::dds::HealthState::finished, "recording closed");
    std::printf("twin-record: %s: %llu messages, %llu missing, %.1f MB\n", options.out.c_str(),
                static_cast<unsigned long long>(summary["messages"].get<std::uint64_t>()),
                static_cast<unsigned long long>(summary["missing"].get<std::uint64_t>()),
                summary["file_bytes"].get<std::uint64_t>() / 1e6);
    for (const auto& [topic, t] : summary["topics"].items()) {
      std::printf("  %-22s %10llu messages %8llu missing\n", topic.c_str(),
                  static_cast<unsigned long long>(t["messages"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(t["missing"].get<std::uint64_t>()));
    }
    std::fflush(stdout);
    if (!options.summary_json.empty()) std::ofstream(options.summary_json) << summary.dump(2) << "\n";
    status = 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
  }
  twin::dds::exit_process(status);
}
