#pragma once
// Repeated runs of one manoeuvre (the same straight line or J-turn driven n times):
// the runs are put on a common grid and summarised point by point, so a model trace can
// be judged against the spread of the measurements rather than against one run.
//
// Grid: the overlap of all runs, [max_j x_j.front(), min_j x_j.back()], from its start
// in steps of `step` (the last point is the last one <= the overlap end, within 1e-9
// step); each run is interpolated linearly onto it. The abscissa is time (s) or
// travelled distance (m), the same kind for all runs (distance aligns runs driven at
// slightly different speeds by where the car is on the track, time by when).
//
// At each grid point, over the n run values y_1..y_n:
//   mean  ybar = sum y_j / n
//   s     = sqrt(sum (y_j - ybar)^2 / (n - 1))            sample standard deviation
//   t     = t(1 - alpha/2, n - 1)                         Student-t quantile (Boost.Math)
//   confidence band of the mean:   ybar +- t s / sqrt(n)
//   prediction band of one run:    ybar +- t s sqrt(1 + 1/n)
// The confidence band is the default (BandKind::confidence): the seed study (by-wire
// car, straight line and J-turn) judged the model by the Student-t confidence interval of
// the mean of the measured runs. The prediction band is the looser question "would this
// trace pass for one more run?", and is always computed too.
//
// Example: n = 3, alpha = 0.05: t(0.975, 2) = 4.303, so the confidence half-width is
// 4.303 s / sqrt(3) = 2.484 s, the prediction half-width 4.303 s sqrt(4/3) = 4.968 s.
//
// Errors (std::invalid_argument, naming the run by its name or index): fewer than 2 runs,
// mismatched abscissa kinds, a run with fewer than 2 samples or unequal x/y lengths,
// NaN/Inf, an abscissa that is not strictly increasing (run and index: a car standing
// still repeats its travelled distance, so trim stand-still before using distance),
// no overlap, a step that is not finite and > 0, alpha outside (0, 1).
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace twin::metrics {

enum class AbscissaKind { time, distance };  // s or m
std::string to_string(AbscissaKind k);       // "time" | "distance"

// One run: samples (x_i, y_i), x strictly increasing. name labels error messages and
// reports ("run 3, 2021-05-12 14:03"); empty: the run is named by its index.
struct RunSeries {
  std::string name;
  AbscissaKind kind = AbscissaKind::time;
  std::vector<double> x;  // s or m, strictly increasing
  std::vector<double> y;  // the channel, its unit
};

enum class BandKind { confidence, prediction };

struct RepeatedRunsOptions {
  double step = 0.0;    // grid step, unit of the abscissa, > 0 (required)
  double alpha = 0.05;  // 1 - confidence level: 0.05 for 95 %
};

// Per-point summary on the common grid; every vector has x.size() entries.
struct RunStatistics {
  AbscissaKind kind = AbscissaKind::time;
  std::size_t runs = 0;           // n
  double alpha = 0.05;
  double t_quantile = 0.0;        // t(1 - alpha/2, n - 1)
  std::vector<double> x;          // grid, unit of the abscissa
  std::vector<double> mean;       // ybar
  std::vector<double> std_dev;    // s (n - 1 in the denominator)
  std::vector<double> ci_lower, ci_upper;  // ybar -+ t s / sqrt(n)
  std::vector<double> pi_lower, pi_upper;  // ybar -+ t s sqrt(1 + 1/n)
  const std::vector<double>& lower(BandKind b) const { return b == BandKind::confidence ? ci_lower : pi_lower; }
  const std::vector<double>& upper(BandKind b) const { return b == BandKind::confidence ? ci_upper : pi_upper; }
};

// Student-t quantile t(p, dof): P(T <= t) = p, 0 < p < 1, dof > 0.
double student_t_quantile(double p, double dof);

// Aligns the runs on the common grid and summarises them (see the header comment).
RunStatistics summarize_runs(const std::vector<RunSeries>& runs, const RepeatedRunsOptions& options);

// How much of a model trace lies inside a band of the runs.
struct BandShare {
  BandKind band = BandKind::confidence;
  std::size_t points = 0;  // grid points the model covers (its span, no extrapolation)
  std::size_t inside = 0;  // of those, points with lower <= model <= upper
  double share = 0.0;      // inside / points, [0, 1]
};

// model: a trace of the same abscissa kind, strictly increasing x, interpolated linearly
// at the grid points inside its span. Throws std::invalid_argument if the kinds differ,
// the model is bad (as a run), or it covers no grid point.
BandShare share_inside(const RunStatistics& stats, const RunSeries& model,
                       BandKind band = BandKind::confidence);

}  // namespace twin::metrics
