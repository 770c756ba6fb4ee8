#pragma once
// twinctl simulate: integrates a model file (twin/models) over time with one of the
// twin/mbs formulations and writes every (or every Nth) step to CSV or MCAP (json
// messages on twin/simulation that Foxglove plots). No DDS.
#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace twin::services {

struct SimulateOptions {
  std::string model;        // model file (YAML)
  std::string out;          // .csv or .mcap
  std::string inputs;       // CSV of the model inputs ("" : none)
  std::string summary_json;  // also write the summary as JSON here ("" : no)
  std::vector<std::string> overrides;  // --set PATH=VALUE, applied to the model file
  std::vector<std::string> columns;    // --columns: write t and these only (empty: all)
  double duration = 0.0;    // s
  // Unset: the model file's solver settings (or the integrator's defaults).
  std::optional<double> dt, alpha, tolerance, penalty_xi, penalty_omega;
  std::optional<int> max_iterations;
  std::optional<std::string> formulation;  // ali3p | matrixr | penalty
  std::string solver = "auto";             // auto | sparse | cholmod | dense
  int every = 1;                           // write every Nth step (and the first and last)
  int max_halvings = 6;                    // retries of a step that does not converge
  bool full_newton = false;                // refactorize at every Newton iteration
  bool quiet = false;                      // no progress lines, no per-retry lines
};

// Runs a simulation; returns the exit status: 0 done, 1 the integration failed (no
// convergence at the smallest step, interrupted, I/O error; the output written so far is
// kept and valid), 2 bad input (model file, inputs file, options, inconsistent initial
// state). Messages go to stderr, prefixed "twinctl simulate: ".
int run_simulate(const SimulateOptions& options);

// Registers `twinctl simulate`.
void add_simulate_command(CLI::App& app, int& exit_code);

}  // namespace twin::services
