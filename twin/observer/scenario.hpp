#pragma once
// Benchmark scenarios of the observers: a truth simulated with the exact model, sensor
// readings of it with Gaussian noise, and the errors of an estimate against it.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/observer/filter.hpp"
#include "twin/observer/sensor.hpp"

namespace twin::observer {

struct TruthRun {
  std::vector<double> t;              // s, the step times (t[0] = 0, the initial state)
  std::vector<Eigen::VectorXd> q, qd;  // the true coordinates and velocities at each t
  // ... and the rest of the true state at each t: accelerations, the force elements' own
  // states (a tire's deflection) and the inputs, for the truth of outputs (StateOutputs).
  std::vector<Eigen::VectorXd> qdd, force_state, input_value;
  // The true state at step i (state: a Data of the model, overwritten).
  void state_at(std::size_t i, mbs::Data& state) const {
    state.t = t[i];
    state.q = q[i];
    state.qd = qd[i];
    state.qdd = qdd[i];
    state.force_state = force_state[i];
    state.input_value = input_value[i];
  }
  // The readings taken at each t (empty where none): its true value plus N(0, sigma^2),
  // every `every` steps, or for a sensor with a rate (SensorSpec::rate) at the first step
  // at or after each multiple of its period. None at t = 0.
  std::vector<std::vector<Measurement>> readings;
  // The independent coordinates of the truth's integrator (matrix-R; empty otherwise).
  std::vector<int> independent;
  long steps = 0, retried = 0;  // multibody integrations, and steps retried in halves
};

// Simulates `truth` from its initial state for `duration` s in steps of dt with the given
// integrator options; throws std::runtime_error when a step fails.
TruthRun simulate_truth(std::shared_ptr<const mbs::Model> truth, const std::vector<SensorSpec>& sensors,
                        const mbs::IntegratorOptions& o, double dt, double duration, int every, std::uint64_t seed);

// A truth that is what a filter's own model says it is, for consistency tests: the
// initial independent coordinates and velocities drawn from N(x0, diag(initial_sigma^2)),
// and after every step a draw from the filter's plant noise Q(dt) (white acceleration of
// density acceleration_psd on each independent coordinate) added to z and zd, the
// dependent coordinates made to follow. Needs the matrix-R formulation. With `inputs`, the
// model inputs are set before each step (as the filters set theirs).
struct ProcessNoise {
  double acceleration_psd = 0.0;
  Eigen::VectorXd initial_sigma;  // 2 nz (z first); empty: the model's initial state exactly
};
TruthRun simulate_truth(std::shared_ptr<const mbs::Model> truth, const std::vector<SensorSpec>& sensors,
                        const mbs::IntegratorOptions& o, double dt, double duration, int every, std::uint64_t seed,
                        const ProcessNoise& noise, const InputFunction& inputs = {});

// Root-mean-square errors of a coordinate's estimate over the run (all steps after t = 0).
struct CoordinateErrors {
  double position = 0.0;  // rad or m
  double velocity = 0.0;  // rad/s or m/s
};
CoordinateErrors rms_errors(const std::vector<double>& estimate_q, const std::vector<double>& estimate_qd,
                            const TruthRun& truth, int coord);

}  // namespace twin::observer
