#pragma once
// Functions of time for drivers and time-varying loads: value and two derivatives, since
// the kinematic problems need Phi_t and Phi_tt.
#include <string>
#include <vector>

namespace twin::mbs {

struct TimeValue {
  double value = 0.0;
  double rate = 0.0;
  double accel = 0.0;
};

struct TimeFunction {
  enum class Kind {
    constant,    // a0
    polynomial,  // sum coeffs[k] t^k
    sine,        // offset + amplitude sin(omega t + phase)
    table,       // piecewise linear through (times, values); constant outside
    input,       // the model input `input` (set in Data by the caller each step)
  };
  Kind kind = Kind::constant;
  std::vector<double> coeffs;  // constant: {a0}; polynomial: a0, a1, ...
  double offset = 0.0, amplitude = 0.0, omega = 0.0, phase = 0.0;
  std::vector<double> times, values;
  int input = -1;
  double scale = 1.0;  // input: value, rate and acceleration times scale (a unit or a ratio)

  static TimeFunction constant_value(double v);
  // Evaluate; inputs are (value, rate, accel) arrays by input index.
  TimeValue operator()(double t, const double* in_value, const double* in_rate,
                       const double* in_accel) const;
};

}  // namespace twin::mbs
