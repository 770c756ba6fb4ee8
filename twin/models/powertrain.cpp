#include "twin/models/powertrain.hpp"

#include "twin/models/drivetrain.hpp"

#include <algorithm>
#include <cmath>

namespace twin::models {
namespace {

// A table held constant beyond its ends (an engine map is not extrapolated).
double held(const mbs::Table& t, double u, double* slope) {
  if (u <= t.x.front()) {
    *slope = 0.0;
    return t.y.front();
  }
  if (u >= t.x.back()) {
    *slope = 0.0;
    return t.y.back();
  }
  *slope = t.slope(u);
  return t(u);
}

int clamp_gear(const EngineGearboxSpec& s, double g) {
  const int n = static_cast<int>(s.gear_ratios.size());
  return std::clamp(static_cast<int>(std::lround(g)), 0, n - 1);
}

class EngineGearbox final : public mbs::Force {
 public:
  explicit EngineGearbox(EngineGearboxSpec s) : s_(std::move(s)) {}
  int state_size() const override { return 1; }
  void initial_state(const double*, double* st) const override { st[0] = 0.0; }
  void evaluate(const mbs::EvalContext& x, double* Q, double* /*K*/, double* C) const override {
    const int n = cols();
    const int gear = x.force_state ? clamp_gear(s_, x.force_state[state_offset()]) : 0;
    const double throttle = s_.throttle(x.t, x.input_value, x.input_rate, x.input_accel).value;
    const EngineState e = engine_state(s_, gear, mean_rate(x), throttle);
    const double i = s_.gear_ratios[static_cast<std::size_t>(gear)] * s_.final_drive;
    const double tau = s_.efficiency * i * e.torque / n;
    for (int k = 0; k < n; ++k) Q[k] += tau;
    if (C) {
      const double c = -s_.efficiency * i * e.torque_slope * i / (n * n);  // -d tau / d qd_j
      for (int k = 0; k < n * n; ++k) C[k] += c;
    }
  }
  // Shift with hysteresis: up while the engine is above the upshift speed, down while it
  // is below the downshift speed (a car started at speed finds its gear in one step).
  void advance_state(const mbs::EvalContext& x, double* st) const override {
    const int top = static_cast<int>(s_.gear_ratios.size()) - 1;
    int g = clamp_gear(s_, st[0]);
    const double w = mean_rate(x) * s_.final_drive;
    while (g < top && w * s_.gear_ratios[static_cast<std::size_t>(g)] > s_.upshift_speed) ++g;
    while (g > 0 && w * s_.gear_ratios[static_cast<std::size_t>(g)] < s_.downshift_speed) --g;
    st[0] = g;
  }
  double dissipated_power(const mbs::EvalContext&) const override { return 0.0; }  // a source, not a damper

 private:
  double mean_rate(const mbs::EvalContext& x) const {
    double m = 0.0;
    for (int d : dofs_) m += x.qd[d];
    return m / cols();
  }
  EngineGearboxSpec s_;
};

class Brake final : public mbs::Force {
 public:
  explicit Brake(BrakeSpec s) : s_(std::move(s)) {}
  int state_size() const override { return 1; }
  // The pads first grip the disc where it starts.
  void initial_state(const double* q, double* st) const override { st[0] = q[dofs_[0]]; }
  void evaluate(const mbs::EvalContext& x, double* Q, double* K, double* C) const override {
    const Pads p = pads(x);
    if (p.sticking) {
      Q[0] += p.trial;
      if (K) K[0] += s_.stiffness;
      if (C) C[0] += s_.damping;
    } else {  // sliding at the friction limit
      Q[0] += std::copysign(p.limit, p.trial);
    }
  }
  void advance_state(const mbs::EvalContext& x, double* st) const override {
    const double th = x.q[dofs_[0]];
    const double a = st[0];
    const double reach = torque_limit(x) / s_.stiffness;  // the largest deflection the pads hold
    st[0] = th - std::clamp(th - a, -reach, reach);
  }
  double dissipated_power(const mbs::EvalContext& x) const override {
    const double w = x.qd[dofs_[0]];
    const Pads p = pads(x);
    return p.sticking ? s_.damping * w * w : p.limit * std::abs(w);
  }

 private:
  // The pads' trial (elastic) torque, the friction limit, and whether they stick.
  struct Pads {
    double trial, limit;
    bool sticking;
  };
  Pads pads(const mbs::EvalContext& x) const {
    const double th = x.q[dofs_[0]], w = x.qd[dofs_[0]];
    const double trial = -s_.stiffness * (th - anchor_of(x, th)) - s_.damping * w;
    const double limit = torque_limit(x);
    return {trial, limit, std::abs(trial) <= limit};
  }
  double torque_limit(const mbs::EvalContext& x) const {
    return s_.gain * std::max(0.0, s_.pressure(x.t, x.input_value, x.input_rate, x.input_accel).value);
  }
  double anchor_of(const mbs::EvalContext& x, double th) const {
    if (!x.force_state) return th;  // no state kept: an unloaded spring (pure Coulomb while turning)
    return x.force_state[state_offset()];
  }
  BrakeSpec s_;
};

bool positive(double v) { return v > 0.0 && std::isfinite(v); }

}  // namespace

EngineState engine_state(const EngineGearboxSpec& s, int gear, double mean_wheel_rate, double throttle) {
  EngineState e;
  const double i = s.gear_ratios.at(static_cast<std::size_t>(gear)) * s.final_drive;
  e.speed = i * mean_wheel_rate;
  const double th = std::clamp(throttle, 0.0, 1.0);
  // Launch clutch: below idle the engine holds idle speed and slips the clutch.
  double full_slope = 0.0, drag_slope = 0.0;
  const double full = held(s.full_load, std::max(e.speed, s.idle_speed), &full_slope);
  if (e.speed < s.idle_speed) full_slope = 0.0;
  const double drag = held(s.drag, e.speed, &drag_slope);
  const double fade = std::clamp(e.speed / s.idle_speed, 0.0, 1.0);  // drag fades out towards stand-still
  const double fade_slope = (e.speed > 0.0 && e.speed < s.idle_speed) ? 1.0 / s.idle_speed : 0.0;
  e.torque = th * full - (1.0 - th) * drag * fade;
  e.torque_slope = th * full_slope - (1.0 - th) * (drag_slope * fade + drag * fade_slope);
  return e;
}

void add_engine_gearbox(mbs::ModelBuilder& b, const std::string& label, const std::vector<mbs::CoordId>& wheels,
                        const EngineGearboxSpec& spec) {
  const std::string what = "engine '" + label + "'";
  std::vector<int> dofs = coordinate_dofs(wheels, what);
  spec.full_load.validate(what + " full_load");
  spec.drag.validate(what + " drag");
  if (!positive(spec.idle_speed)) throw mbs::ModelError(what + ": idle_speed must be positive (rad/s)");
  if (spec.gear_ratios.empty()) throw mbs::ModelError(what + ": no gear ratios");
  for (std::size_t k = 0; k < spec.gear_ratios.size(); ++k) {
    if (!positive(spec.gear_ratios[k])) throw mbs::ModelError(what + ": gear ratio " + std::to_string(k + 1) + " must be positive");
    if (k > 0 && !(spec.gear_ratios[k] < spec.gear_ratios[k - 1]))
      throw mbs::ModelError(what + ": gear ratios must decrease from first gear up (gear " + std::to_string(k + 1) + ")");
    // After an upshift the engine must land above the downshift speed, or the box hunts.
    if (k > 0 && !(spec.upshift_speed * spec.gear_ratios[k] / spec.gear_ratios[k - 1] > spec.downshift_speed))
      throw mbs::ModelError(what + ": an upshift into gear " + std::to_string(k + 1) +
                            " lands below the downshift speed (the gearbox would hunt): lower downshift_speed");
  }
  if (!positive(spec.final_drive)) throw mbs::ModelError(what + ": final_drive must be positive");
  if (!(spec.efficiency > 0.0 && spec.efficiency <= 1.0)) throw mbs::ModelError(what + ": efficiency must be in (0, 1]");
  if (!positive(spec.downshift_speed) || !(spec.upshift_speed > spec.downshift_speed))
    throw mbs::ModelError(what + ": need 0 < downshift_speed < upshift_speed (engine rad/s)");
  for (double y : spec.drag.y)
    if (y < 0.0) throw mbs::ModelError(what + ": drag torques are magnitudes (>= 0 N m)");
  auto f = std::make_unique<EngineGearbox>(spec);
  f->set_dofs(std::move(dofs));
  f->set_label(label);
  b.add_force(std::move(f));
}

void add_brake(mbs::ModelBuilder& b, const std::string& label, mbs::CoordId spin, const BrakeSpec& spec) {
  const std::string what = "brake '" + label + "'";
  if (!positive(spec.gain)) throw mbs::ModelError(what + ": gain must be positive (N m per unit of pressure)");
  if (!positive(spec.stiffness)) throw mbs::ModelError(what + ": stiffness must be positive (N m/rad)");
  if (!(spec.damping >= 0.0) || !std::isfinite(spec.damping)) throw mbs::ModelError(what + ": damping must be >= 0");
  auto f = std::make_unique<Brake>(spec);
  f->set_dofs(coordinate_dofs({spin}, what));
  f->set_label(label);
  b.add_force(std::move(f));
}

}  // namespace twin::models
