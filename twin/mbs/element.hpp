#pragma once
// Constraints and forces: the two kinds of element a Model is made of. Each element
// touches a few coordinates (its dofs, in local column order) and writes small dense
// blocks over them; the assembler scatters the blocks into the sparse system matrices
// through maps computed once per model, so a step never allocates.
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace twin::mbs {

// cos and sin of an angle coordinate, kept with the value they belong to: in matrix-R the
// independent angles stay fixed through the position iterations and the velocity and
// acceleration problems, which evaluate them again and again.
struct TrigCache {
  double angle = std::numeric_limits<double>::quiet_NaN();
  double c = 1.0, s = 0.0;
};

// What an element sees when it is evaluated. Pointers index the global q (size nq).
struct EvalContext {
  double t = 0.0;
  const double* q = nullptr;
  const double* qd = nullptr;
  // Accelerations, for the inertial force elements (Force::inertial()); null reads as
  // zero (the acceleration problem evaluates Q at qdd = 0 and moves their inertia into
  // its matrix).
  const double* qdd = nullptr;
  // External inputs (kinematic guidance, tire forces...), by input index: value, first and
  // second time derivative. May be null when a model has no inputs.
  const double* input_value = nullptr;
  const double* input_rate = nullptr;
  const double* input_accel = nullptr;
  // Per coordinate, owned by the System that made the context (never shared between
  // threads); may be null.
  TrigCache* trig = nullptr;
  // The force elements' own states (Data::force_state, at the start of the step being
  // solved; an element reads its slice at Force::state_offset()), and the step: dt > 0
  // while a step of dt is solved, 0 outside a step (an element then answers for its
  // current state without advancing it). force_state may be null (no state kept: an
  // element with state answers its steady value).
  const double* force_state = nullptr;
  double dt = 0.0;
  // Data::applied_force (nq), added to Q by the System; null: none.
  const double* applied_force = nullptr;
  // cos and sin of coordinate i.
  void cos_sin(int i, double& c, double& s) const {
    const double th = q[i];
    if (!trig) {
      c = std::cos(th);
      s = std::sin(th);
      return;
    }
    TrigCache& k = trig[i];
    if (k.angle != th) {
      k.angle = th;
      ::sincos(th, &k.s, &k.c);  // (glibc: one call for both)
    }
    c = k.c;
    s = k.s;
  }
};

class Element {
 public:
  virtual ~Element() = default;
  const std::vector<int>& dofs() const { return dofs_; }
  int cols() const { return static_cast<int>(dofs_.size()); }
  const std::string& label() const { return label_; }
  void set_label(std::string label) { label_ = std::move(label); }
  // Called by the builder: the global coordinate index of each local column.
  void set_dofs(std::vector<int> dofs) { dofs_ = std::move(dofs); }

 protected:
  std::vector<int> dofs_;
  std::string label_;
};

// Phi(q, t) = 0, rows() equations. Jacobians are written row-major, rows() x cols(), into
// a buffer the caller has zeroed.
class Constraint : public Element {
 public:
  virtual int rows() const = 0;
  // phi (rows) and, when jac is not null, Phi_q restricted to dofs().
  virtual void evaluate(const EvalContext& x, double* phi, double* jac) const = 0;
  // (d/dt Phi_q) qd: the velocity-dependent part of the constraint acceleration.
  virtual void jdot_qd(const EvalContext& x, double* out) const = 0;
  // Phi_t and Phi_tt, for rheonomic constraints (drivers). Default: none.
  virtual bool time_dependent() const { return false; }
  virtual void time_derivatives(const EvalContext& x, double* phi_t, double* phi_tt) const;
};

// A generalized force Q(q, qd, t) over dofs(), with its tangent matrices K = -dQ/dq and
// C = -dQ/dqd (cols() x cols(), row-major, caller-zeroed; null when not wanted).
//
// Inertial elements (a rotor spinning on a carrier body: kinetic energy that is not a
// constant quadratic form in qd) are forces too: Q = -(d/dt dT/dqd - dT/dq), affine in
// qdd (x.qdd), with the configuration-dependent mass block -dQ/dqdd from inertia(). The
// formulations add that block wherever they use M as a matrix (leading matrices, the
// projections' metric, the acceleration problem) and leave the residual M qdd - Q as it
// is, Q carrying the element's share of the inertia.
class Force : public Element {
 public:
  virtual void evaluate(const EvalContext& x, double* Q, double* K, double* C) const = 0;
  virtual bool inertial() const { return false; }
  // False when evaluate() never writes K or C (the assembly and products skip them).
  virtual bool has_tangents() const { return true; }
  // -dQ/dqdd (cols() x cols(), row-major, symmetric, caller-zeroed), at x.q.
  virtual void inertia(const EvalContext& /*x*/, double* /*M*/) const {}
  // The element's share of the kinetic energy (inertial elements).
  virtual double kinetic_energy(const EvalContext& /*x*/) const { return 0.0; }
  // Elements with internal state (a tire's deflection, a stick-slip state): its size,
  // its initial value, and its update over a converged step (x at the end of the step,
  // x.dt the step; s holds the state at the start and receives the one at the end). The
  // state lives in Data::force_state, so copies of a Data (an observer's) carry it.
  virtual int state_size() const { return 0; }
  // q: the positions a Data starts from (Model::q0).
  virtual void initial_state(const double* /*q*/, double* /*s*/) const {}
  virtual void advance_state(const EvalContext& /*x*/, double* /*s*/) const {}
  int state_offset() const { return state_offset_; }
  void set_state_offset(int offset) { state_offset_ = offset; }
  // Stored energy (springs, gravity-like fields); dissipative elements return 0.
  virtual double potential_energy(const EvalContext& /*x*/) const { return 0.0; }
  // Energy lost per unit time (dampers, friction): lets a test close the energy balance.
  virtual double dissipated_power(const EvalContext& /*x*/) const { return 0.0; }
  // What the element reports at a state, for estimates and simulation outputs (a tire's
  // forces and slips, a spring's deflection): the quantities' names and units, fixed per
  // element, and their values at x (quantities().size() of them; x.dt = 0: the element's
  // current state, not advanced). Outputs name them "<label>.<name>" (ForceOutputs).
  struct Quantity {
    std::string name, unit;
  };
  virtual std::vector<Quantity> quantities() const { return {}; }
  virtual void report(const EvalContext& /*x*/, double* /*out*/) const {}

 private:
  int state_offset_ = 0;
};

}  // namespace twin::mbs
