#pragma once
// TMeasy, the semi-physical handling tire model of G. Rill:
//   [R1] G. Rill, "Road Vehicle Dynamics: Fundamentals and Modeling", CRC Press 2012,
//        ch. 3 (3.4 longitudinal and lateral forces, 3.5-3.7 generalized slip and
//        combined forces, 3.8 first-order tire dynamics);
//   [R2] G. Rill, "TMeasy - A Handling Tire Model based on a three-dimensional slip
//        approach", Proc. XXIII Int. Symp. on Dynamics of Vehicles on Roads and Tracks
//        (IAVSD), Qingdao 2013;
//   [R3] G. Rill, "An Engineer's Guess on Tyre Parameter made possible with TMeasy", 2017.
// What is implemented (equations in docs/tires.md):
//  - the force characteristic F(s) from (dF0, sM, FM, sS, FS): rational function up to
//    sM, cubic (Hermite, zero slope at both ends) from sM to sS, FS beyond;
//  - the load dependence from the values at FzN and 2 FzN: quadratic through the origin
//    for dF0, FM, FS; linear for sM, sS, the trail and the rolling resistance;
//  - combined slip with the TMeasy normalisation (s_hat_xN, s_hat_yN) and the
//    generalized slip s = |(sx / s_hat_xN, sy / s_hat_yN)|, Fx = F cos(phi), Fy = F sin(phi);
//  - aligning torque Mz = -L (n/L)(sy) Fy, L the contact length 2 sqrt(r0 dz);
//  - rolling resistance My = -fr rs Fz sign(omega) (smoothed);
//  - first-order deflection dynamics in x and y (stiffness c, damping d in series with the
//    slip force, [R1] 3.8) and, at stand-still, a stick state of the contact patch
//    (zero patch slip velocity while the spring force stays inside the peak-force ellipse),
//    so a parked vehicle holds on a slope without creep.
// Not implemented: camber (gamma is ignored), bore torque, turn slip, parking torque.
//
// Slips (TMeasy's own definitions, [R1] 3.3): vsx = vx - rD omega, vsy = vy,
// sx = -vsx / (rD |omega| + vN), sy = -vsy / (rD |omega| + vN); vN > 0 keeps them finite
// at stand-still. rD = r0 - dz / 3 (dynamic rolling radius, [R1] 3.2.3), dz = Fz / cz.
// TireOutput::kappa = sx and TireOutput::alpha = atan(-sy). With TireInput::slip_given:
// sx = kappa, sy = -tan(alpha).
#include <array>
#include <string>

#include "twin/tire/tire.hpp"

namespace twin::tire {

// One direction's force characteristic, at the nominal load FzN ([0]) and at 2 FzN ([1]).
struct TmeasyCurve {
  std::array<double, 2> df0{};      // N (per unit slip), initial slope dF/ds at s = 0
  std::array<double, 2> s_max{};    // -, slip at the force maximum sM
  std::array<double, 2> f_max{};    // N, maximum force FM
  std::array<double, 2> s_slide{};  // -, slip where full sliding starts sS (> sM)
  std::array<double, 2> f_slide{};  // N, sliding force FS
};

// A characteristic evaluated at one load (and friction scale).
struct TmeasyCurveAtLoad {
  double df0 = 0.0, s_max = 0.0, f_max = 0.0, s_slide = 0.0, f_slide = 0.0;
};

// The compiled parameter set. Immutable during a simulation (an observer that estimates a
// friction scale passes it in TireInput::mu_scale).
struct TmeasyModel {
  std::string name;                   // where the parameters came from (file name)
  double fz_nominal = 0.0;            // N, FzN
  double unloaded_radius = 0.0;       // m, r0
  double vertical_stiffness = 0.0;    // N/m, cz (for dz = Fz/cz: rD and the contact length)
  TmeasyCurve longitudinal, lateral;  // x and y characteristics
  // Pneumatic trail n/L as a function of |sy| ([R1] 3.4.4): value at sy = 0, slip where
  // it crosses zero (sy0) and slip where it returns to zero (syE > sy0); at FzN, 2 FzN.
  std::array<double, 2> trail_n0{};   // -, (n/L) at zero slip
  std::array<double, 2> trail_sy0{};  // -
  std::array<double, 2> trail_sye{};  // -
  std::array<double, 2> rolling_resistance{};  // -, fr at FzN, 2 FzN
  double cx = 0.0, dx = 0.0;  // N/m, N s/m: longitudinal tread/carcass stiffness, damping
  double cy = 0.0, dy = 0.0;  // N/m, N s/m: lateral
  double v_normalizing = 0.01;  // m/s, vN in the slip denominators
  // m/s: below this speed (max of rD|omega|, |vx|, |vy|) the contact patch may stick
  // (deflection dynamics with zero patch slip velocity); also the smoothing speed of the
  // sign in the rolling resistance. 0 disables the stick state.
  double v_standstill = 0.1;
};

// Load interpolation ([R2]): quadratic through (0, 0), (FzN, x1), (2 FzN, x2)
//   X(Fz) = Fz/FzN [ (2 x1 - x2/2) - (x1 - x2/2) Fz/FzN ]     (dF0, FM, FS)
// and linear through (FzN, x1), (2 FzN, x2)                   (sM, sS, trail, fr)
//   X(Fz) = x1 + (x2 - x1)(Fz/FzN - 1).
double load_quadratic(const std::array<double, 2>& x, double fz, double fz_nominal);
double load_linear(const std::array<double, 2>& x, double fz, double fz_nominal);

// The characteristic at load fz and friction scale mu: FM, FS, sM, sS scale with mu
// (dF0 does not: the tread stiffness does not change with the road).
TmeasyCurveAtLoad curve_at_load(const TmeasyCurve& c, double fz, double fz_nominal,
                                double mu_scale = 1.0);

// F(s) for s >= 0 and its derivative dF/ds; f_over_s = F/s (= dF0 at s = 0), the global
// derivative the deflection dynamics use. Precondition: sM > 0, sS > sM, FM > 0;
// dF0 < 2 FM / sM is raised to 2 FM / sM (the rational part would overshoot FM).
struct CurveValue {
  double f = 0.0, df_ds = 0.0, f_over_s = 0.0;
};
CurveValue characteristic(const TmeasyCurveAtLoad& c, double s);

// Steady-state forces: no deflection dynamics (the slip force is the tire force).
// Partials as documented in TireOutput.
TireOutput tmeasy_steady(const TmeasyModel& m, const TireInput& in);

// The tire deflection of the contact patch against the rim (x, y of the contact frame).
struct TmeasyState {
  double xe = 0.0;  // m
  double ye = 0.0;  // m
};

// First-order dynamics ([R1] 3.8): the slip force at the patch slip velocity vs + de_dt
// balances the tread spring-damper,  F_slip(vs + de_dt) = c e + d de_dt, with F_slip
// linearised by its global derivative k = (F/s) / (s_hat_N (rD |omega| + vN)):
//   de_dt = (F_slip(vs) - c e) / (d + k),  F = c e + d de_dt.
// In the stick state (see TmeasyModel::v_standstill): de_dt = -vs, F = c e - d vs.
// Needs slip from velocities (in.slip_given false: throws std::invalid_argument).
struct TmeasyRates {
  TireOutput out;          // forces from the deflection (partials at fixed state)
  TmeasyState rate;        // m/s, d/dt of the state
  bool stick = false;      // the patch sticks (stand-still)
};
TmeasyRates tmeasy_dynamic(const TmeasyModel& m, const TireInput& in, const TmeasyState& s);

// One semi-implicit (linearly implicit Euler) step of the deflection over dt with the slip
// force and k frozen at the start:  e+ = (e + dt F_slip/(d+k)) / (1 + dt c/(d+k)); in the
// stick state e+ = e - dt vs. Updates `s` and returns the forces at the end of the step
// (partials: of those forces with respect to the inputs, the state at the start fixed:
// the tangent an implicit integrator of the vehicle needs). Stable for any dt > 0.
TireOutput tmeasy_step(const TmeasyModel& m, const TireInput& in, TmeasyState& s, double dt,
                       bool* stick = nullptr);

// Parameter file (YAML, schema in docs/tires.md and examples/tires/). Throws
// TireFileError naming the file, line and key of a missing, unknown or bad entry.
TmeasyModel load_tmeasy(const std::string& path);
TmeasyModel parse_tmeasy(const std::string& yaml_text, const std::string& name);
// Checks the ranges (positive values, sS > sM at both loads, dF0 >= 2 FM/sM); throws
// TireFileError (line 0) naming the field.
void validate(const TmeasyModel& m);

}  // namespace twin::tire
