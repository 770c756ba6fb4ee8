#pragma once
// The interface every tire model of twin::tire shares: contact kinematics and load in
// (TireInput), forces, moments and the partial derivatives a Newton tangent needs out
// (TireOutput). Models are pure functions of a const model (parameters compiled from a
// file) and the input; the only state is the tire deflection of the TMeasy model, kept by
// the caller (see tmeasy.hpp).
//
// Axes: the contact-point frame (ISO 8855 / TYDEX C-axis): x forward along the wheel
// heading in the road plane, z the road normal upwards, y = z x x (to the left). Forces
// and moments act on the wheel, at the contact point, in these axes. Units: SI (N, m,
// rad, s).
//
// Slip conventions (both models, one sign rule, the one the .tir coefficients assume):
//   longitudinal slip  kappa = -(vx - r_e omega) / |vx|      (> 0 when driving)
//   slip angle         tan(alpha) = vy / |vx|                 (TYDEX sign: Fy < 0 for
//                                                              alpha > 0, it opposes vy)
// Each model regularises the denominators at low speed in its own documented way.
#include <stdexcept>
#include <string>

namespace twin::tire {

// Bad user input in a parameter file: the message starts with "file:line: " (line 0 when
// the problem is not at one line, e.g. a missing entry) and names the field.
class TireFileError : public std::runtime_error {
 public:
  TireFileError(std::string file, int line, std::string field, const std::string& what)
      : std::runtime_error(file + ":" + std::to_string(line) + ": " + what),
        file_(std::move(file)), line_(line), field_(std::move(field)), message_(what) {}
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }
  const std::string& message() const { return message_; }  // without "file:line: "

 private:
  std::string file_;
  int line_ = 0;
  std::string field_;
  std::string message_;
};

// Contact kinematics and load at one wheel.
struct TireInput {
  double fz = 0.0;     // N, normal load (>= 0; <= 0 gives zero forces)
  double vx = 0.0;     // m/s, contact-point velocity of the wheel (rim material), x
  double vy = 0.0;     // m/s, same, y
  double omega = 0.0;  // rad/s, wheel spin about its axle (> 0 rolling forward)
  double gamma = 0.0;  // rad, camber (inclination) angle, TYDEX sign
  double mu_scale = 1.0;  // -, road friction relative to the conditions of the parameters
  // Slips: by default the model computes them from (vx, vy, omega) and reports them in
  // TireOutput. With slip_given = true it uses these values instead (pure slip sweeps,
  // rig tests); the velocity partials are then those at fixed slip.
  bool slip_given = false;
  double kappa = 0.0;  // -, longitudinal slip (used only when slip_given)
  double alpha = 0.0;  // rad, slip angle (used only when slip_given)
};

// Partial derivatives of (Fx, Fy, Mz) with respect to one input.
struct TirePartials {
  double fx = 0.0, fy = 0.0, mz = 0.0;
};

struct TireOutput {
  double fx = 0.0;  // N, longitudinal force on the wheel
  double fy = 0.0;  // N, lateral force
  double mx = 0.0;  // N m, overturning moment (0 for models without it)
  double my = 0.0;  // N m, rolling resistance moment (opposes omega)
  double mz = 0.0;  // N m, aligning moment
  double kappa = 0.0;  // -, the longitudinal slip the model used
  double alpha = 0.0;  // rad, the slip angle the model used
  // Newton tangent. With slip from velocities: d/dvx [1/(m/s)], d/dvy, d/domega [1/(rad/s)]
  // at fixed fz, gamma, deflection state. With slip_given: d_dkappa and d_dalpha instead
  // (the d_dv* are then zero).
  TirePartials d_dvx, d_dvy, d_domega;
  TirePartials d_dkappa, d_dalpha;
};

}  // namespace twin::tire
