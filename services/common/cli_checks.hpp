#pragma once
// Checks of command-line values that the services share.
#include <CLI/CLI.hpp>

namespace twin::services {

// A finite number >= 0 (CLI::NonNegativeNumber lets "nan" and "inf" through: neither is
// below 0).
CLI::Validator finite_non_negative();

}  // namespace twin::services
