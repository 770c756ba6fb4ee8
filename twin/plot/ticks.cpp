#include "twin/plot/ticks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace twin::plot {

namespace {

std::string printf_string(const char* fmt, int prec, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, prec, v);
  return buf;
}

// Multiples of step inside [lo, hi], snapped so that round-off gives 0.3, not
// 0.30000000000000004, and never -0.
std::vector<double> multiples(double lo, double hi, double step) {
  std::vector<double> v;
  const double first = std::ceil(lo / step - 1e-9);
  const double last = std::floor(hi / step + 1e-9);
  for (double k = first; k <= last; k += 1.0) {
    double t = k * step;
    if (std::abs(t) < 1e-9 * step) t = 0.0;
    v.push_back(t);
  }
  return v;
}

}  // namespace

double nice_step(double raw) {
  if (!(raw > 0.0) || !std::isfinite(raw)) {
    throw std::invalid_argument("twin::plot::nice_step: raw step must be finite and > 0");
  }
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw * (1.0 - 1e-12)) return m * mag;
  }
  return 10.0 * mag;
}

std::string format_linear_tick(double value, double step) {
  if (value == 0.0) return "0";
  const double a = std::abs(value);
  if (a >= 1e6 || step < 1e-4) return printf_string("%.*g", 3, value);
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return printf_string("%.*f", decimals, value);
}

std::string format_log_tick(double value) {
  const double e = std::log10(value);
  if (e < -3.0 - 1e-9 || e >= 5.0 - 1e-9) return printf_string("%.*g", 3, value);
  const int decimals = std::max(0, static_cast<int>(-std::floor(e + 1e-9)));
  return printf_string("%.*f", decimals, value);
}

Ticks linear_ticks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo) || target < 1) {
    throw std::invalid_argument("twin::plot::linear_ticks: need finite lo < hi and target >= 1");
  }
  // The smallest 1-2-5 step with at most `target` intervals; smaller ones while that
  // leaves fewer than two ticks inside (3.6 .. 4.4 with step 0.5 has only 4).
  double step = nice_step((hi - lo) / target);
  Ticks t;
  t.major = multiples(lo, hi, step);
  while (t.major.size() < 2) {
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    step *= mantissa < 1.5 ? 0.5 : (mantissa < 3.0 ? 0.5 : 0.4);  // 1 -> 0.5, 2 -> 1, 5 -> 2
    t.major = multiples(lo, hi, step);
  }
  for (double v : t.major) t.labels.push_back(format_linear_tick(v, step));
  return t;
}

Ticks log_ticks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo > 0.0) || !(hi > lo) || target < 1) {
    throw std::invalid_argument("twin::plot::log_ticks: need finite 0 < lo < hi and target >= 1");
  }
  const double elo = std::log10(lo), ehi = std::log10(hi);
  const int first = static_cast<int>(std::ceil(elo - 1e-9));
  const int last = static_cast<int>(std::floor(ehi + 1e-9));
  Ticks t;
  const int decades = last - first + 1;
  if (decades >= 2) {
    const int every = std::max(1, (decades - 1 + target - 1) / target);
    for (int k = first; k <= last; ++k) {
      if ((k - first) % every == 0) {
        t.major.push_back(std::pow(10.0, k));
        t.labels.push_back(format_log_tick(t.major.back()));
      }
    }
    if (every == 1) {
      for (int k = first - 1; k <= last; ++k) {
        for (int m = 2; m <= 9; ++m) {
          const double v = m * std::pow(10.0, k);
          if (v >= lo * (1 - 1e-12) && v <= hi * (1 + 1e-12)) t.minor.push_back(v);
        }
      }
    }
    return t;
  }
  // Less than two decades inside: 1, 2, 5 x 10^k.
  for (int k = first - 1; k <= last; ++k) {
    for (double m : {1.0, 2.0, 5.0}) {
      const double v = m * std::pow(10.0, k);
      if (v >= lo * (1 - 1e-12) && v <= hi * (1 + 1e-12)) {
        t.major.push_back(v);
        t.labels.push_back(format_log_tick(v));
      }
    }
  }
  if (t.major.size() >= 2) return t;
  // A narrow range (e.g. 3 .. 4.5): linear ticks read best.
  return linear_ticks(lo, hi, target);
}

}  // namespace twin::plot
