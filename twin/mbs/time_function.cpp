#include "twin/mbs/time_function.hpp"

#include <algorithm>
#include <cmath>

namespace twin::mbs {

TimeFunction TimeFunction::constant_value(double v) {
  TimeFunction f;
  f.kind = Kind::constant;
  f.coeffs = {v};
  return f;
}

TimeValue TimeFunction::operator()(double t, const double* in_value, const double* in_rate,
                                   const double* in_accel) const {
  TimeValue r;
  switch (kind) {
    case Kind::constant:
      r.value = coeffs.empty() ? 0.0 : coeffs[0];
      break;
    case Kind::polynomial: {
      // Horner for the value and both derivatives at once.
      for (auto it = coeffs.rbegin(); it != coeffs.rend(); ++it) {
        r.accel = r.accel * t + 2.0 * r.rate;
        r.rate = r.rate * t + r.value;
        r.value = r.value * t + *it;
      }
      break;
    }
    case Kind::sine: {
      const double a = omega * t + phase;
      r.value = offset + amplitude * std::sin(a);
      r.rate = amplitude * omega * std::cos(a);
      r.accel = -amplitude * omega * omega * std::sin(a);
      break;
    }
    case Kind::table: {
      if (times.empty()) break;
      if (t <= times.front()) {
        r.value = values.front();
      } else if (t >= times.back()) {
        r.value = values.back();
      } else {
        const auto k = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
        const double h = times[k + 1] - times[k];
        r.rate = (values[k + 1] - values[k]) / h;
        r.value = values[k] + r.rate * (t - times[k]);
      }
      break;
    }
    case Kind::input:
      if (input >= 0 && in_value) {
        r.value = scale * in_value[input];
        r.rate = in_rate ? scale * in_rate[input] : 0.0;
        r.accel = in_accel ? scale * in_accel[input] : 0.0;
      }
      break;
  }
  return r;
}

}  // namespace twin::mbs
