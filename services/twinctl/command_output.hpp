#pragma once
// What twinctl comfort and twinctl validate do alike at their end: the JSON report to a
// file or stdout, and the exit status of a failure.
#include <string>

#include <nlohmann/json.hpp>

namespace twin::services {

// Writes j, indented, to path; "" or "-" is stdout. Throws std::runtime_error when the
// file cannot be written.
void write_json_report(const nlohmann::json& j, const std::string& path);

// Call from a catch (...) block: prints prefix + the message of the exception being
// handled and returns the exit status: 2 for bad input (InputProblem,
// std::invalid_argument), 1 for any other failure.
int exit_status_of_current_exception(const char* prefix);

}  // namespace twin::services
