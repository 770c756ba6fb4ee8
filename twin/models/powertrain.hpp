#pragma once
// The by-wire car's powertrain and brakes, as force elements on wheel spin coordinates.
//
// Engine and automatic gearbox (add_engine_gearbox): engine torque from the throttle,
//   T_e = throttle T_full(w_e) - (1 - throttle) T_drag(w_e),
// through the gear ratio i_g, the final drive i_f and the efficiency eta to an open
// differential, which gives each of its n wheels the same torque eta i_g i_f T_e / n. The
// engine turns with the wheels, w_e = i_g i_f (mean spin rate of the driven wheels): a
// locked clutch, except below idle speed, where a launch clutch slips (full-load torque
// taken at idle speed, drag faded out to zero at stand-still, so a stopped car is neither
// pushed nor held by the engine). The gear is the element's state: after every converged
// step it shifts up when w_e exceeds upshift_speed and down below downshift_speed, one
// gear per step, instantaneously (no shift time, no torque interruption: assumptions).
// The drive torque acts on the spin coordinates, so its reaction goes to the bodies that
// coordinate is measured against (the knuckles: as from wheel-hub motors; a
// chassis-mounted differential would put it into the chassis instead, a difference in
// the pitch reaction under traction only).
//
// Brake (add_brake): a brake disc on one wheel spin coordinate, its friction torque
// limited to T_max = gain * pressure (the brake line pressure, an input). Elasto-plastic
// (stick-slip): the pads hold the disc with a stiff torsional spring k and damper d about
// an anchor angle, the element's state; where |k (theta - anchor) + d theta_dot| would
// exceed T_max they slide at T_max, and after each converged step the anchor is dragged
// along so the spring never holds more than T_max. A held wheel does not creep (its
// torque comes from a deflection, not from a speed); a turning one gets the Coulomb
// torque with no velocity regularization to tune.
#include <string>
#include <vector>

#include "twin/mbs/forces.hpp"
#include "twin/mbs/model_builder.hpp"
#include "twin/mbs/time_function.hpp"

namespace twin::models {

struct EngineGearboxSpec {
  mbs::Table full_load;            // engine speed (rad/s) -> full-throttle torque (N m); held beyond its ends
  mbs::Table drag;                 // engine speed (rad/s) -> closed-throttle drag torque (N m, >= 0)
  double idle_speed = 0.0;         // rad/s (> 0)
  std::vector<double> gear_ratios; // first gear first, > 0, decreasing
  double final_drive = 1.0;        // > 0
  double efficiency = 1.0;         // (0, 1]
  double upshift_speed = 0.0;      // engine rad/s
  double downshift_speed = 0.0;    // engine rad/s, < upshift_speed * (next ratio / this ratio)
  mbs::TimeFunction throttle;      // 0..1 (an input, usually)
};

// Engine speed (rad/s) and torque (N m) of a spec at a gear (0-based), for a mean spin
// rate of the driven wheels and a throttle: what the element computes, exposed for
// tests and for reports. torque_slope is dT_e/dw_e.
struct EngineState {
  double speed = 0.0, torque = 0.0, torque_slope = 0.0;
};
EngineState engine_state(const EngineGearboxSpec& s, int gear, double mean_wheel_rate, double throttle);

// Throws ModelError naming `label` for a bad spec or coordinate list.
void add_engine_gearbox(mbs::ModelBuilder& b, const std::string& label, const std::vector<mbs::CoordId>& wheels,
                        const EngineGearboxSpec& spec);

struct BrakeSpec {
  double gain = 0.0;       // N m of friction torque per unit of pressure (> 0)
  double stiffness = 0.0;  // N m/rad, the pads' hold on the disc while sticking (> 0)
  double damping = 0.0;    // N m s/rad (>= 0)
  mbs::TimeFunction pressure;  // the brake line pressure (an input; negative values count as 0)
};

void add_brake(mbs::ModelBuilder& b, const std::string& label, mbs::CoordId spin, const BrakeSpec& spec);

}  // namespace twin::models
