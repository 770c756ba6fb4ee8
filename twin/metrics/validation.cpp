#include "twin/metrics/validation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace twin::metrics {

namespace {

constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

[[noreturn]] void fail(std::string_view context, const std::string& what) {
  throw std::invalid_argument(std::string(context) + ": " + what);
}

std::string num(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

// acos of a correlation ratio that round-off may push a hair outside [-1, 1].
double phase_of(double ratio) { return std::acos(std::clamp(ratio, -1.0, 1.0)) / std::numbers::pi; }

}  // namespace

void check_finite(std::span<const double> v, std::string_view name, std::string_view context) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      const char* kind = std::isnan(v[i]) ? "NaN" : (v[i] > 0 ? "+Inf" : "-Inf");
      fail(context, std::string(name) + "[" + std::to_string(i) + "] is " + kind);
    }
  }
}

double check_uniform_time(std::span<const double> t, std::string_view name,
                          std::string_view context, double rel_tolerance) {
  if (t.size() < 2) {
    fail(context, std::string(name) + " has " + std::to_string(t.size()) +
                      " samples; at least 2 are needed");
  }
  check_finite(t, name, context);
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (!(t[i] > t[i - 1])) {
      fail(context, std::string(name) + " is not strictly increasing at index " +
                        std::to_string(i) + " (" + num(t[i - 1]) + " then " + num(t[i]) + ")");
    }
  }
  const double dt = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double step = t[i] - t[i - 1];
    if (std::abs(step - dt) > rel_tolerance * dt) {
      fail(context, std::string(name) + " is not uniform at index " + std::to_string(i) +
                        ": step " + num(step) + " against mean step " + num(dt) +
                        " (relative tolerance " + num(rel_tolerance) + ")");
    }
  }
  return dt;
}

std::vector<double> resample_linear(std::span<const double> t_src, std::span<const double> v_src,
                                    std::span<const double> t_dst,
                                    double extrapolation_tolerance) {
  constexpr std::string_view ctx = "resample_linear";
  if (!(extrapolation_tolerance >= 0.0) || !std::isfinite(extrapolation_tolerance)) {
    fail(ctx, "extrapolation_tolerance must be finite and >= 0, got " + num(extrapolation_tolerance));
  }
  if (t_src.size() != v_src.size()) {
    fail(ctx, "source time has " + std::to_string(t_src.size()) + " samples, source values " +
                  std::to_string(v_src.size()));
  }
  if (t_src.size() < 2) {
    fail(ctx, "source has " + std::to_string(t_src.size()) + " samples; at least 2 are needed");
  }
  check_finite(t_src, "source time", ctx);
  check_finite(v_src, "source values", ctx);
  check_finite(t_dst, "target time", ctx);
  for (std::size_t i = 1; i < t_src.size(); ++i) {
    if (!(t_src[i] > t_src[i - 1])) {
      fail(ctx, "source time is not strictly increasing at index " + std::to_string(i) + " (" +
                    num(t_src[i - 1]) + " then " + num(t_src[i]) + ")");
    }
  }
  const double t0 = t_src.front(), t1 = t_src.back();
  std::vector<double> out(t_dst.size());
  for (std::size_t k = 0; k < t_dst.size(); ++k) {
    const double t = t_dst[k];
    if (t < t0 - extrapolation_tolerance || t > t1 + extrapolation_tolerance) {
      const double gap = t < t0 ? t0 - t : t - t1;
      fail(ctx, "target time[" + std::to_string(k) + "] = " + num(t) + " lies " + num(gap) +
                    " outside the source span [" + num(t0) + ", " + num(t1) +
                    "], beyond the extrapolation tolerance " + num(extrapolation_tolerance));
    }
    if (t <= t0) {
      out[k] = v_src.front();
    } else if (t >= t1) {
      out[k] = v_src.back();
    } else {
      // First source instant > t; t lies in [t_src[j-1], t_src[j]).
      const auto it = std::upper_bound(t_src.begin(), t_src.end(), t);
      const std::size_t j = static_cast<std::size_t>(it - t_src.begin());
      const double w = (t - t_src[j - 1]) / (t_src[j] - t_src[j - 1]);
      out[k] = v_src[j - 1] + w * (v_src[j] - v_src[j - 1]);
    }
  }
  return out;
}

std::string to_string(Normaliser n) {
  switch (n) {
    case Normaliser::range: return "range";
    case Normaliser::rms: return "rms";
    case Normaliser::abs_mean: return "abs_mean";
  }
  return "unknown";
}

namespace {

// What compare() and ValidationAccumulator both reduce a pair of traces to.
struct Moments {
  std::size_t n = 0;
  double sum_m = 0, sum_c = 0;           // for the means
  double smm = 0, scc = 0, smc = 0;      // raw second moments (psi)
  double see = 0, se = 0;                // errors
  double dmm = 0, dcc = 0, dmc = 0;      // centred sums: sum (m - mbar)^2, ...
  double max_abs = 0, mmin = 0, mmax = 0;
};

ValidationMetrics finish(const Moments& mo, const CompareOptions& options, std::string_view ctx) {
  const std::size_t n = mo.n;
  const double nd = static_cast<double>(n);
  const double mbar = mo.sum_m / nd, cbar = mo.sum_c / nd;
  const double mmin = mo.mmin, mmax = mo.mmax;

  ValidationMetrics r;
  r.samples = n;
  r.psi_mm = mo.smm;
  r.psi_cc = mo.scc;
  r.psi_mc = mo.smc;
  if (!(r.psi_mm > 0.0)) {
    fail(ctx, "the measured trace has zero energy (all samples are 0): the normalised metrics "
              "(Sprague-Geers, Russell, Theil, NRMSE) are relative to it and undefined");
  }
  const double mse = mo.see / nd;
  r.mean_error = mo.se / nd;
  r.max_abs_error = mo.max_abs;
  r.rmse = std::sqrt(mse);

  r.normaliser = options.normaliser;
  switch (options.normaliser) {
    case Normaliser::range: r.normaliser_value = mmax - mmin; break;
    case Normaliser::rms: r.normaliser_value = std::sqrt(r.psi_mm / nd); break;
    case Normaliser::abs_mean: r.normaliser_value = std::abs(mbar); break;
  }
  // Zero, or a round-off residue of it (the mean of a sampled sine is 1e-17, not 0).
  const double max_abs_m = std::max(std::abs(mmin), std::abs(mmax));
  if (!(r.normaliser_value > 1e-12 * max_abs_m)) {
    fail(ctx, "the NRMSE normaliser '" + to_string(options.normaliser) +
                  "' of the measured trace is zero" +
                  (options.normaliser == Normaliser::range ? " (the measured trace is constant)"
                                                           : " (the measured mean is zero)") +
                  "; choose another Normaliser");
  }
  r.nrmse = r.rmse / r.normaliser_value;

  // Theil. The denominator is > 0 since psi_mm > 0.
  r.theil_u = r.rmse / (std::sqrt(r.psi_mm / nd) + std::sqrt(r.psi_cc / nd));
  const double var_m = std::max(0.0, mo.dmm / nd), var_c = std::max(0.0, mo.dcc / nd);
  const double s_m = std::sqrt(var_m), s_c = std::sqrt(var_c);
  const double cov = mo.dmc / nd;
  if (mse > 0.0) {
    // MSE = (cbar - mbar)^2 + (s_c - s_m)^2 + 2 (s_c s_m - cov) holds exactly in real
    // arithmetic; each part is divided by the directly summed MSE, so UM + US + UC = 1
    // checks the moments (tests/unit/metrics_validation_test.cpp).
    r.theil_um = (cbar - mbar) * (cbar - mbar) / mse;
    r.theil_us = (s_c - s_m) * (s_c - s_m) / mse;
    r.theil_uc = 2.0 * (s_c * s_m - cov) / mse;
  } else {
    r.theil_um = r.theil_us = r.theil_uc = nan_v;
    r.undefined.push_back("theil_um/us/uc: model equals measured (MSE = 0), nothing to split");
  }

  // Sprague-Geers and Russell.
  r.sg_magnitude = std::sqrt(r.psi_cc / r.psi_mm) - 1.0;
  if (r.psi_cc > 0.0) {
    const double ratio = r.psi_mc / std::sqrt(r.psi_mm * r.psi_cc);
    r.sg_phase = phase_of(ratio);
    r.sg_combined = std::hypot(r.sg_magnitude, r.sg_phase);
    const double mr = (r.psi_cc - r.psi_mm) / std::sqrt(r.psi_mm * r.psi_cc);
    r.russell_magnitude = std::copysign(std::log10(1.0 + std::abs(mr)), mr);
    r.russell_phase = r.sg_phase;
    r.russell_comprehensive = std::sqrt(std::numbers::pi / 4.0 *
                                        (r.russell_magnitude * r.russell_magnitude +
                                         r.russell_phase * r.russell_phase));
  } else {
    r.sg_phase = r.sg_combined = nan_v;
    r.russell_magnitude = r.russell_phase = r.russell_comprehensive = nan_v;
    r.undefined.push_back("sg_phase, sg_combined: the model trace has zero energy");
    r.undefined.push_back("russell_*: the model trace has zero energy");
  }

  if (var_m > 0.0 && var_c > 0.0) {
    r.pearson_r = std::clamp(cov / (s_m * s_c), -1.0, 1.0);
  } else {
    r.pearson_r = nan_v;
    r.undefined.push_back(std::string("pearson_r: the ") +
                          (var_m > 0.0 ? "model" : "measured") + " trace is constant");
  }
  return r;
}

}  // namespace

ValidationMetrics compare(std::span<const double> measured, std::span<const double> model,
                          const CompareOptions& options) {
  constexpr std::string_view ctx = "twin::metrics::compare";
  if (measured.size() != model.size()) {
    fail(ctx, "measured has " + std::to_string(measured.size()) + " samples, model " +
                  std::to_string(model.size()) + "; align them first (resample_linear)");
  }
  if (measured.size() < 2) {
    fail(ctx, "the series have " + std::to_string(measured.size()) +
                  " samples; at least 2 are needed");
  }
  check_finite(measured, "measured", ctx);
  check_finite(model, "model", ctx);

  const std::size_t n = measured.size();
  const double nd = static_cast<double>(n);

  // Pass 1: means and extremes.
  CompensatedSum sm, sc;
  double mmin = measured[0], mmax = measured[0];
  for (std::size_t i = 0; i < n; ++i) {
    sm.add(measured[i]);
    sc.add(model[i]);
    mmin = std::min(mmin, measured[i]);
    mmax = std::max(mmax, measured[i]);
  }
  const double mbar = sm.value() / nd, cbar = sc.value() / nd;

  // Pass 2: raw and centred second moments, errors.
  CompensatedSum smm, scc, smc, see, se, dmm, dcc, dmc;
  double max_abs = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double m = measured[i], c = model[i], e = c - m;
    smm.add(m * m);
    scc.add(c * c);
    smc.add(m * c);
    see.add(e * e);
    se.add(e);
    const double dm = m - mbar, dc = c - cbar;
    dmm.add(dm * dm);
    dcc.add(dc * dc);
    dmc.add(dm * dc);
    max_abs = std::max(max_abs, std::abs(e));
  }
  Moments mo;
  mo.n = n;
  mo.sum_m = sm.value();
  mo.sum_c = sc.value();
  mo.smm = smm.value();
  mo.scc = scc.value();
  mo.smc = smc.value();
  mo.see = see.value();
  mo.se = se.value();
  mo.dmm = dmm.value();
  mo.dcc = dcc.value();
  mo.dmc = dmc.value();
  mo.max_abs = max_abs;
  mo.mmin = mmin;
  mo.mmax = mmax;
  return finish(mo, options, ctx);
}

void ValidationAccumulator::add(double m, double c) {
  if (!std::isfinite(m) || !std::isfinite(c)) {
    const double v = std::isfinite(m) ? c : m;
    const char* kind = std::isnan(v) ? "NaN" : (v > 0 ? "+Inf" : "-Inf");
    fail("ValidationAccumulator", std::string(std::isfinite(m) ? "model" : "measured") + " sample " +
                                      std::to_string(n_) + " is " + kind);
  }
  if (n_ == 0) km_ = m, kc_ = c, mmin_ = m, mmax_ = m;
  ++n_;
  const double e = c - m, dm = m - km_, dc = c - kc_;
  sm_.add(m);
  sc_.add(c);
  smm_.add(m * m);
  scc_.add(c * c);
  smc_.add(m * c);
  se_.add(e);
  see_.add(e * e);
  sdm_.add(dm);
  sdc_.add(dc);
  sdmm_.add(dm * dm);
  sdcc_.add(dc * dc);
  sdmc_.add(dm * dc);
  mmin_ = std::min(mmin_, m);
  mmax_ = std::max(mmax_, m);
  max_abs_ = std::max(max_abs_, std::abs(e));
}

void ValidationAccumulator::add(std::span<const double> measured, std::span<const double> model) {
  constexpr std::string_view ctx = "ValidationAccumulator";
  if (measured.size() != model.size()) {
    fail(ctx, "measured has " + std::to_string(measured.size()) + " samples, model " +
                  std::to_string(model.size()));
  }
  check_finite(measured, "measured", ctx);
  check_finite(model, "model", ctx);
  for (std::size_t i = 0; i < measured.size(); ++i) add(measured[i], model[i]);
}

ValidationMetrics ValidationAccumulator::metrics(const CompareOptions& options) const {
  constexpr std::string_view ctx = "twin::metrics::ValidationAccumulator";
  if (n_ < 2) fail(ctx, "the series have " + std::to_string(n_) + " samples; at least 2 are needed");
  const double nd = static_cast<double>(n_);
  Moments mo;
  mo.n = n_;
  mo.sum_m = sm_.value();
  mo.sum_c = sc_.value();
  mo.smm = smm_.value();
  mo.scc = scc_.value();
  mo.smc = smc_.value();
  mo.see = see_.value();
  mo.se = se_.value();
  const double dm = sdm_.value(), dc = sdc_.value();
  mo.dmm = sdmm_.value() - dm * dm / nd;
  mo.dcc = sdcc_.value() - dc * dc / nd;
  mo.dmc = sdmc_.value() - dm * dc / nd;
  mo.max_abs = max_abs_;
  mo.mmin = mmin_;
  mo.mmax = mmax_;
  return finish(mo, options, ctx);
}

ValidationMetrics compare(std::span<const double> time, std::span<const double> measured,
                          std::span<const double> model, const CompareOptions& options) {
  constexpr std::string_view ctx = "twin::metrics::compare";
  if (time.size() != measured.size()) {
    fail(ctx, "time has " + std::to_string(time.size()) + " samples, measured " +
                  std::to_string(measured.size()));
  }
  check_uniform_time(time, "time", ctx);
  return compare(measured, model, options);
}

}  // namespace twin::metrics
