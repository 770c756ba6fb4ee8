// twinctl: the twin's command-line tool (recordings, sessions, simulate, comfort, validate,
// a road mesh onto twin/terrain/mesh).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "services/common/node.hpp"
#include "services/twinctl/estimate_command.hpp"
#include "services/twinctl/mcap_commands.hpp"
#include "services/twinctl/metrics_commands.hpp"
#include "services/twinctl/plot_command.hpp"
#include "services/twinctl/simulate_command.hpp"
#include "services/twinctl/terrain_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"twinctl: tools of the vehicle digital twin"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("twinctl ") + TWIN_VERSION);
  int exit_code = 0;
  twin::services::add_mcap_commands(app, exit_code);
  twin::services::add_session_commands(app, exit_code);
  twin::services::add_simulate_command(app, exit_code);
  twin::services::add_estimate_commands(app, exit_code);
  twin::services::add_plot_command(app, exit_code);
  twin::services::add_metrics_commands(app, exit_code);
  twin::services::add_terrain_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; a bad option or value is bad input, 2, as every
    // command's own input errors (CLI11's codes, 105 and up, say less to scripts).
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "twinctl: %s\n", e.what());
    return 1;
  }
  twin::dds::exit_process(exit_code);
}
