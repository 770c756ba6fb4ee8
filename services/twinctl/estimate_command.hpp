#pragma once
// twinctl estimate: runs an observer (twin/observer) over a recorded or synthetic session
// and writes the estimates, their standard deviations, the innovations and NIS per
// measurement time, and a JSON summary (RMSE against the truth where the session has
// it, cost per filter step). twinctl observer-session: generates such a session from a
// model and an observer configuration (the sensors' readings with their noise, and the
// truth). No DDS.
namespace CLI {
class App;
}

namespace twin::services {

void add_estimate_commands(CLI::App& app, int& exit_code);

}  // namespace twin::services
