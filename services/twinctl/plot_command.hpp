#pragma once
// `twinctl plot` (plot_command.cpp).
#include <CLI/CLI.hpp>

namespace twin::services {

// Registers `twinctl plot`: exit 0 written, 2 bad input (file, column, range, option).
void add_plot_command(CLI::App& app, int& exit_code);

}  // namespace twin::services
