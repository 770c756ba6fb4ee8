#pragma once
// Model-validation metrics of one channel: a model trace c against a measured trace m,
// both sampled at the same N instants (uniform step; the caller aligns them, see
// resample_linear). The definitions, with m_i measured and c_i model (computed), i = 1..N:
//
//   error e_i = c_i - m_i (model minus measured; mean_error > 0: the model reads high)
//   RMSE  = sqrt(mean(e^2))
//   NRMSE = RMSE / D, D from the measured trace (Normaliser, default: range)
//
//   Theil (1966) inequality coefficient, bounded in [0, 1] (0: identical traces):
//     U   = sqrt(mean(e^2)) / (sqrt(mean(m^2)) + sqrt(mean(c^2)))
//   with the decomposition of MSE = mean(e^2) = (cbar - mbar)^2 + (s_c - s_m)^2
//   + 2 (1 - r) s_c s_m (population standard deviations s, Pearson r) into proportions
//     UM = (cbar - mbar)^2 / MSE            bias
//     US = (s_c - s_m)^2 / MSE              variance
//     UC = 2 (1 - r) s_c s_m / MSE          covariance,   UM + US + UC = 1.
//
//   Sprague & Geers (2004), integrals over the record (uniform step: sums; dt cancels)
//     psi_mm = int m^2,  psi_cc = int c^2,  psi_mc = int m c
//     M = sqrt(psi_cc / psi_mm) - 1                      magnitude (0: same energy)
//     P = acos(psi_mc / sqrt(psi_mm psi_cc)) / pi        phase, in [0, 1]
//     C = sqrt(M^2 + P^2)                                combined
//
//   Russell (1997), same integrals:
//     mr = (psi_cc - psi_mm) / sqrt(psi_mm psi_cc)
//     RM = sign(mr) log10(1 + |mr|)                      magnitude
//     RP = acos(psi_mc / sqrt(psi_mm psi_cc)) / pi       phase (equal to Sprague-Geers P)
//     RC = sqrt(pi / 4 (RM^2 + RP^2))                    comprehensive
//
//   Pearson r = sum((m - mbar)(c - cbar)) / sqrt(sum (m - mbar)^2 sum (c - cbar)^2)
//
// Acceptance values (tests/unit/metrics_validation_test.cpp): c = 1.1 m gives M = 0.100,
// P = 0, U = 0.0476, RM = 0.0759; a sine shifted by 18 deg over whole periods gives
// P = 0.100, M = 0.
//
// Numerics: every sum is compensated (Neumaier), and the centred moments use a second
// pass over the means, so 10^6 samples of a signal with a large offset keep their digits.
//
// Errors: std::invalid_argument for bad input, with a message that names the series and
// the index (NaN/Inf, lengths, fewer than 2 samples, time not increasing or not uniform,
// zero-energy measured trace, zero normaliser). A metric that the input leaves undefined
// without the input being wrong (the phase of a model that is identically zero, the
// correlation with a constant trace, the Theil proportions of identical traces) is a
// quiet NaN, and ValidationMetrics::undefined says which and why. No other number is
// returned when it would be wrong.
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace twin::metrics {

// Neumaier's compensated sum: the error of each addition is carried in a second term,
// so sum of N terms is accurate to about one ulp of the result instead of N ulps.
class CompensatedSum {
 public:
  void add(double x) {
    const double t = sum_ + x;
    if (std::abs(sum_) >= std::abs(x)) {
      comp_ += (sum_ - t) + x;
    } else {
      comp_ += (x - t) + sum_;
    }
    sum_ = t;
  }
  double value() const { return sum_ + comp_; }

 private:
  double sum_ = 0.0;
  double comp_ = 0.0;
};

// Throws std::invalid_argument "<context>: <name>[i] is NaN" (or +Inf / -Inf) at the
// first non-finite value.
void check_finite(std::span<const double> v, std::string_view name, std::string_view context);

// Checks a time base: at least 2 samples, finite, strictly increasing, and uniform: every
// step within rel_tolerance of the mean step (t.back() - t.front()) / (N - 1). Throws
// std::invalid_argument naming the first offending index. Returns the mean step, s.
double check_uniform_time(std::span<const double> t, std::string_view name,
                          std::string_view context, double rel_tolerance = 1e-6);

// Linear interpolation of a model series (t_src strictly increasing, v_src, both finite
// and equally long, >= 2 samples) onto the measured instants t_dst (finite, any order).
// Instants before t_src.front() or after t_src.back() by at most extrapolation_tolerance
// (s, >= 0) take the end value (held, not extrapolated); farther ones are refused with a
// std::invalid_argument naming the index and the gap. Returns t_dst.size() values.
std::vector<double> resample_linear(std::span<const double> t_src, std::span<const double> v_src,
                                    std::span<const double> t_dst,
                                    double extrapolation_tolerance = 0.0);

// Normaliser D of the NRMSE, from the measured trace.
//  range:    max(m) - min(m). Default: it has the unit of the signal, does not move with
//            an offset, and stays finite for zero-mean oscillatory channels
//            (accelerations, yaw rate, steering), for which |mean| tends to zero.
//  rms:      sqrt(mean(m^2)); equals the Theil-style "relative r.m.s. error".
//  abs_mean: |mean(m)|; only for channels with a clear non-zero level (speed, load).
enum class Normaliser { range, rms, abs_mean };
std::string to_string(Normaliser n);  // "range" | "rms" | "abs_mean"

struct CompareOptions {
  Normaliser normaliser = Normaliser::range;
};

struct ValidationMetrics {
  std::size_t samples = 0;        // N
  double mean_error = 0.0;        // mean(c - m), unit of the signal
  double max_abs_error = 0.0;     // max |c - m|, unit of the signal
  double rmse = 0.0;              // unit of the signal
  double nrmse = 0.0;             // RMSE / normaliser_value, dimensionless
  Normaliser normaliser = Normaliser::range;
  double normaliser_value = 0.0;  // D, unit of the signal (> 0)
  double theil_u = 0.0;           // [0, 1]
  double theil_um = 0.0;          // bias proportion
  double theil_us = 0.0;          // variance proportion
  double theil_uc = 0.0;          // covariance proportion (UM + US + UC = 1)
  double psi_mm = 0.0;            // sum m^2 dt with dt = 1 (the ratios do not depend on dt)
  double psi_cc = 0.0;            // sum c^2
  double psi_mc = 0.0;            // sum m c
  double sg_magnitude = 0.0;      // Sprague-Geers M, >= -1
  double sg_phase = 0.0;          // Sprague-Geers P, [0, 1]
  double sg_combined = 0.0;       // Sprague-Geers C
  double russell_magnitude = 0.0;      // RM
  double russell_phase = 0.0;          // RP, [0, 1]
  double russell_comprehensive = 0.0;  // RC
  double pearson_r = 0.0;         // [-1, 1]
  // Names of the fields that are NaN because the input leaves them undefined, each with
  // the reason ("pearson_r: model trace is constant"). Empty in the usual case.
  std::vector<std::string> undefined;
};

// measured and model: equally long (>= 2), finite, sampled at the same uniform instants.
// Throws std::invalid_argument for bad input (see the header comment); in particular a
// measured trace with zero energy (all zeros) is refused, since M, U, RM and the
// normalisers are all relative to it, and so is a zero normaliser (constant measured
// trace with Normaliser::range, zero mean with Normaliser::abs_mean; "zero" is below
// 1e-12 max |m|, the round-off residue of a sum that should vanish).
ValidationMetrics compare(std::span<const double> measured, std::span<const double> model,
                          const CompareOptions& options = {});

// Streaming form of compare(): aligned pairs (measured, model) are added one at a time,
// and metrics() at any time gives what compare() gives on everything added so far, in
// O(1) time and memory. The sums are compensated (CompensatedSum): n, sum m, sum c,
// sum m^2, sum c^2, sum m c, sum e, sum e^2, and the centred moments from sums of the
// deviations from the first pair (d_m = m - m_1, d_c = c - c_1: sum d, sum d^2, sum d_m d_c,
// so an offset much larger than the signal does not cancel the digits), max |e|, min and
// max of m. Equal to compare() to round-off (tests/unit/metrics_validation_test.cpp: 1e-12
// relative on seeded series); the differences are in the last digits of the centred
// moments (one pass about m_1 against compare()'s second pass about the mean).
class ValidationAccumulator {
 public:
  // Throws std::invalid_argument "ValidationAccumulator: measured sample N is NaN" (or
  // the model's, or +Inf/-Inf) and adds nothing.
  void add(double measured, double model);
  void add(std::span<const double> measured, std::span<const double> model);  // same length, all checked first
  std::size_t samples() const { return n_; }
  // As compare() on the pairs added; throws as compare() (fewer than 2 pairs, zero
  // energy, zero normaliser).
  ValidationMetrics metrics(const CompareOptions& options = {}) const;
  void reset() { *this = ValidationAccumulator{}; }

 private:
  std::size_t n_ = 0;
  double km_ = 0.0, kc_ = 0.0;  // the first pair
  CompensatedSum sm_, sc_, smm_, scc_, smc_, se_, see_, sdm_, sdc_, sdmm_, sdcc_, sdmc_;
  double mmin_ = 0.0, mmax_ = 0.0, max_abs_ = 0.0;
};

// As above, after checking the common time base (s): same length as the series, strictly
// increasing and uniform (check_uniform_time).
ValidationMetrics compare(std::span<const double> time, std::span<const double> measured,
                          std::span<const double> model, const CompareOptions& options = {});

}  // namespace twin::metrics
