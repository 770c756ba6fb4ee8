#include "twin/metrics/repeated_runs.hpp"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "twin/metrics/validation.hpp"

namespace twin::metrics {

namespace {

constexpr std::string_view ctx_summary = "twin::metrics::summarize_runs";

[[noreturn]] void fail(std::string_view context, const std::string& what) {
  throw std::invalid_argument(std::string(context) + ": " + what);
}

std::string num(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

std::string label(const RunSeries& r, std::size_t index) {
  return r.name.empty() ? "run " + std::to_string(index) : "run " + std::to_string(index) + " '" + r.name + "'";
}

void check_run(const RunSeries& r, const std::string& who, std::string_view context) {
  if (r.x.size() != r.y.size()) {
    fail(context, who + " has " + std::to_string(r.x.size()) + " abscissa values and " +
                      std::to_string(r.y.size()) + " values");
  }
  if (r.x.size() < 2) {
    fail(context, who + " has " + std::to_string(r.x.size()) + " samples; at least 2 are needed");
  }
  check_finite(r.x, who + " x", context);
  check_finite(r.y, who + " y", context);
  for (std::size_t i = 1; i < r.x.size(); ++i) {
    if (!(r.x[i] > r.x[i - 1])) {
      fail(context, who + ": " + to_string(r.kind) + " is not strictly increasing at index " +
                        std::to_string(i) + " (" + num(r.x[i - 1]) + " then " + num(r.x[i]) + ")");
    }
  }
}

// Linear interpolation of a checked run at an abscissa inside its span, walking a cursor
// forward (the grid is increasing).
double interpolate(const RunSeries& r, double x, std::size_t& cursor) {
  while (cursor + 2 < r.x.size() && r.x[cursor + 1] < x) ++cursor;
  const double x0 = r.x[cursor], x1 = r.x[cursor + 1];
  const double w = std::clamp((x - x0) / (x1 - x0), 0.0, 1.0);
  return r.y[cursor] + w * (r.y[cursor + 1] - r.y[cursor]);
}

}  // namespace

std::string to_string(AbscissaKind k) { return k == AbscissaKind::time ? "time" : "distance"; }

double student_t_quantile(double p, double dof) {
  if (!(p > 0.0 && p < 1.0)) fail("twin::metrics::student_t_quantile", "p must be in (0, 1), got " + num(p));
  if (!(dof > 0.0) || !std::isfinite(dof)) {
    fail("twin::metrics::student_t_quantile", "degrees of freedom must be finite and > 0, got " + num(dof));
  }
  return boost::math::quantile(boost::math::students_t_distribution<double>(dof), p);
}

RunStatistics summarize_runs(const std::vector<RunSeries>& runs, const RepeatedRunsOptions& options) {
  if (runs.size() < 2) {
    fail(ctx_summary, "got " + std::to_string(runs.size()) +
                          " run(s); at least 2 are needed for a standard deviation");
  }
  if (!(options.step > 0.0) || !std::isfinite(options.step)) {
    fail(ctx_summary, "grid step must be finite and > 0, got " + num(options.step));
  }
  if (!(options.alpha > 0.0 && options.alpha < 1.0)) {
    fail(ctx_summary, "alpha must be in (0, 1), got " + num(options.alpha));
  }
  const AbscissaKind kind = runs.front().kind;
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < runs.size(); ++j) {
    if (runs[j].kind != kind) {
      fail(ctx_summary, label(runs[j], j) + " has abscissa " + to_string(runs[j].kind) + ", " +
                            label(runs.front(), 0) + " has " + to_string(kind));
    }
    check_run(runs[j], label(runs[j], j), ctx_summary);
    lo = std::max(lo, runs[j].x.front());
    hi = std::min(hi, runs[j].x.back());
  }
  if (!(hi > lo)) {
    fail(ctx_summary, "the runs do not overlap: the latest start is " + num(lo) +
                          ", the earliest end " + num(hi));
  }

  const std::size_t n = runs.size();
  const double nd = static_cast<double>(n);
  RunStatistics s;
  s.kind = kind;
  s.runs = n;
  s.alpha = options.alpha;
  s.t_quantile = student_t_quantile(1.0 - options.alpha / 2.0, nd - 1.0);

  const std::size_t points =
      static_cast<std::size_t>(std::floor((hi - lo) / options.step + 1e-9)) + 1;
  s.x.resize(points);
  for (std::size_t k = 0; k < points; ++k) s.x[k] = std::min(lo + static_cast<double>(k) * options.step, hi);

  // Values of every run on the grid, run-major.
  std::vector<double> values(n * points);
  for (std::size_t j = 0; j < n; ++j) {
    std::size_t cursor = 0;
    for (std::size_t k = 0; k < points; ++k) values[j * points + k] = interpolate(runs[j], s.x[k], cursor);
  }

  const double ci = s.t_quantile / std::sqrt(nd);
  const double pi = s.t_quantile * std::sqrt(1.0 + 1.0 / nd);
  s.mean.resize(points);
  s.std_dev.resize(points);
  s.ci_lower.resize(points);
  s.ci_upper.resize(points);
  s.pi_lower.resize(points);
  s.pi_upper.resize(points);
  for (std::size_t k = 0; k < points; ++k) {
    double sum = 0.0;
    for (std::size_t j = 0; j < n; ++j) sum += values[j * points + k];
    const double mean = sum / nd;
    double ss = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      const double d = values[j * points + k] - mean;
      ss += d * d;
    }
    const double sd = std::sqrt(ss / (nd - 1.0));
    s.mean[k] = mean;
    s.std_dev[k] = sd;
    s.ci_lower[k] = mean - ci * sd;
    s.ci_upper[k] = mean + ci * sd;
    s.pi_lower[k] = mean - pi * sd;
    s.pi_upper[k] = mean + pi * sd;
  }
  return s;
}

BandShare share_inside(const RunStatistics& stats, const RunSeries& model, BandKind band) {
  constexpr std::string_view ctx = "twin::metrics::share_inside";
  const std::string who = model.name.empty() ? "model" : "model '" + model.name + "'";
  if (model.kind != stats.kind) {
    fail(ctx, who + " has abscissa " + to_string(model.kind) + ", the runs have " + to_string(stats.kind));
  }
  check_run(model, who, ctx);
  const auto& lower = stats.lower(band);
  const auto& upper = stats.upper(band);
  BandShare r;
  r.band = band;
  std::size_t cursor = 0;
  for (std::size_t k = 0; k < stats.x.size(); ++k) {
    const double x = stats.x[k];
    if (x < model.x.front() || x > model.x.back()) continue;
    const double y = interpolate(model, x, cursor);
    ++r.points;
    if (y >= lower[k] && y <= upper[k]) ++r.inside;
  }
  if (r.points == 0) {
    fail(ctx, who + " spans [" + num(model.x.front()) + ", " + num(model.x.back()) +
                  "] and covers no grid point of the runs");
  }
  r.share = static_cast<double>(r.inside) / static_cast<double>(r.points);
  return r;
}

}  // namespace twin::metrics
