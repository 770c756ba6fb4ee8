#pragma once
// The mutable state of a simulation of one Model: what an observer copies, what a step
// advances. Scratch space lives in the Integrator, so many Data can share one.
#include <Eigen/Core>

#include "twin/mbs/model.hpp"

namespace twin::mbs {

struct Data {
  double t = 0.0;           // s, source time
  Eigen::VectorXd q;        // nq, coordinates (m, rad, or unit-vector components)
  Eigen::VectorXd qd;       // nq, velocities
  Eigen::VectorXd qdd;      // nq, accelerations (the trapezoidal rule carries them)
  Eigen::VectorXd lambda;   // nc, ALI3-P Lagrange multipliers (warm start of the next step)
  // Per model input (Model::inputs): value, first and second time derivative, set by the
  // caller before each step (drivers and loads read them at the end-of-step time).
  Eigen::VectorXd input_value, input_rate, input_accel;
  // The force elements' own states (Force::state_size), advanced by each converged step.
  Eigen::VectorXd force_state;
  // Generalized forces added to the model's (nq), or empty for none: an observer's
  // estimate of what the model's forces miss (twin/observer, force estimation).
  Eigen::VectorXd applied_force;

  Data() = default;
  explicit Data(const Model& m);  // q0, qd0, zero accelerations and multipliers
};

// What an element sees of d outside a step (dt 0; no trigonometric cache): for energies,
// outputs and reports.
EvalContext context_of(const Data& d);

// Energies and violations, for reports and tests.
double kinetic_energy(const Model& m, const Data& d);    // 1/2 qd^T M qd + the inertial elements' share
double potential_energy(const Model& m, const Data& d);  // gravity + stored spring energy
struct ConstraintViolation {
  double position = 0.0;  // max |Phi|
  double velocity = 0.0;  // max |Phi_q qd + Phi_t|
};
ConstraintViolation constraint_violation(const Model& m, const Data& d);
// One value per component of every output (points: dim values, coordinates: one).
int output_size(const Model& m);
void evaluate_outputs(const Model& m, const Data& d, double* out);
// Column names matching evaluate_outputs: "tip.x", "tip.y", "theta1".
std::vector<std::string> output_names(const Model& m);
// Their units ("m", "m/s", "rad/s^2", "1" for unit-vector components), and which
// derivative each is (0 value, 1 rate, 2 acceleration).
std::vector<std::string> output_units(const Model& m);
std::vector<int> output_derivatives(const Model& m);
// The unit of a coordinate of that kind, or of its rate (derivative 1) or acceleration (2).
std::string coordinate_unit(CoordinateKind kind, int derivative);

}  // namespace twin::mbs
