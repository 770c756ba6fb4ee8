// Repeated runs: Student-t quantiles, the grid on the overlap, mean, s and bands of a
// case with known values, the share of a model inside the band, refusal of bad runs.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "twin/metrics/repeated_runs.hpp"

#include "test_support.hpp"

namespace twin::metrics {
namespace {

using twin::test::expect_refusal;


// y = f(x) + offset on x = x0, x0 + dx, ..., x1.
RunSeries line_run(std::string name, double x0, double x1, double dx, double slope, double offset,
             AbscissaKind kind = AbscissaKind::distance) {
  RunSeries r;
  r.name = std::move(name);
  r.kind = kind;
  const int n = static_cast<int>(std::lround((x1 - x0) / dx));
  for (int i = 0; i <= n; ++i) {
    const double x = i == n ? x1 : x0 + i * dx;
    r.x.push_back(x);
    r.y.push_back(slope * x + offset);
  }
  return r;
}

TEST(metrics_repeated_runs, StudentTQuantiles) {
  EXPECT_NEAR(student_t_quantile(0.975, 2.0), 4.303, 5e-4);
  EXPECT_NEAR(student_t_quantile(0.975, 2.0), 4.302652729911275, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.975, 9.0), 2.262, 5e-4);
  EXPECT_NEAR(student_t_quantile(0.995, 4.0), 4.604, 5e-4);
  EXPECT_NEAR(student_t_quantile(0.5, 3.0), 0.0, 1e-12);
  expect_refusal([] { student_t_quantile(1.0, 2.0); }, {"(0, 1)"});
}

TEST(metrics_repeated_runs, KnownMeanAndStandardDeviation) {
  // Three runs y = 2x + {-1, 0, +1}: mean 2x, s = 1 everywhere. Different spans and
  // sample steps; the overlap is [1, 9].
  const std::vector<RunSeries> runs{line_run("a", 0.0, 9.0, 0.1, 2.0, -1.0),
                              line_run("b", 1.0, 10.0, 0.25, 2.0, 0.0),
                              line_run("c", 0.5, 9.5, 0.05, 2.0, 1.0)};
  const RunStatistics s = summarize_runs(runs, {0.5, 0.05});
  EXPECT_EQ(s.runs, 3u);
  EXPECT_EQ(s.kind, AbscissaKind::distance);
  ASSERT_EQ(s.x.size(), 17u);  // 1, 1.5, ..., 9
  EXPECT_DOUBLE_EQ(s.x.front(), 1.0);
  EXPECT_DOUBLE_EQ(s.x.back(), 9.0);
  EXPECT_NEAR(s.t_quantile, 4.303, 5e-4);
  const double ci = s.t_quantile / std::sqrt(3.0);
  const double pi = s.t_quantile * std::sqrt(4.0 / 3.0);
  for (std::size_t k = 0; k < s.x.size(); ++k) {
    EXPECT_NEAR(s.mean[k], 2.0 * s.x[k], 1e-12) << k;
    EXPECT_NEAR(s.std_dev[k], 1.0, 1e-12) << k;
    EXPECT_NEAR(s.ci_upper[k] - s.mean[k], ci, 1e-12);
    EXPECT_NEAR(s.mean[k] - s.ci_lower[k], ci, 1e-12);
    EXPECT_NEAR(s.pi_upper[k] - s.mean[k], pi, 1e-12);
  }
  EXPECT_NEAR(ci, 2.484, 5e-4);
  EXPECT_NEAR(pi, 4.968, 5e-4);
}

TEST(metrics_repeated_runs, ShareOfAModelInsideTheBand) {
  const std::vector<RunSeries> runs{line_run("a", 0.0, 10.0, 0.1, 0.0, -1.0, AbscissaKind::time),
                              line_run("b", 0.0, 10.0, 0.1, 0.0, 0.0, AbscissaKind::time),
                              line_run("c", 0.0, 10.0, 0.1, 0.0, 1.0, AbscissaKind::time)};
  const RunStatistics s = summarize_runs(runs, {1.0});  // x = 0..10, band +-2.484 (CI)
  ASSERT_EQ(s.x.size(), 11u);
  // Model y = x - 2: inside the CI band (|y| <= 2.484) for x in [0, 4], 5 of 11 points;
  // inside the prediction band (|y| <= 4.968) for x in [0, 6], 7 of 11 points.
  const RunSeries model = line_run("model", 0.0, 10.0, 0.01, 1.0, -2.0, AbscissaKind::time);
  const BandShare c = share_inside(s, model);
  EXPECT_EQ(c.band, BandKind::confidence);
  EXPECT_EQ(c.points, 11u);
  EXPECT_EQ(c.inside, 5u);
  EXPECT_NEAR(c.share, 5.0 / 11.0, 1e-15);
  const BandShare p = share_inside(s, model, BandKind::prediction);
  EXPECT_EQ(p.inside, 7u);
  // A model covering half the grid is judged on the points it covers.
  const RunSeries half = line_run("half", 5.0, 10.0, 0.5, 0.0, 0.0, AbscissaKind::time);
  const BandShare h = share_inside(s, half);
  EXPECT_EQ(h.points, 6u);
  EXPECT_EQ(h.inside, 6u);
  const RunSeries dist = line_run("d", 0.0, 10.0, 0.5, 0.0, 0.0, AbscissaKind::distance);
  expect_refusal([&] { share_inside(s, dist); }, {"distance", "time"});
  const RunSeries outside = line_run("late", 20.0, 30.0, 0.5, 0.0, 0.0, AbscissaKind::time);
  expect_refusal([&] { share_inside(s, outside); }, {"no grid point"});
}

TEST(metrics_repeated_runs, RefusesBadRuns) {
  const RunSeries a = line_run("a", 0.0, 5.0, 0.5, 1.0, 0.0);
  const RunSeries b = line_run("b", 1.0, 6.0, 0.5, 1.0, 0.0);
  expect_refusal([&] { summarize_runs({a}, {0.5}); }, {"at least 2"});
  RunSeries t = b;
  t.kind = AbscissaKind::time;
  expect_refusal([&] { summarize_runs({a, t}, {0.5}); }, {"run 1 'b'", "time", "distance"});
  const RunSeries far = line_run("far", 10.0, 12.0, 0.5, 1.0, 0.0);
  expect_refusal([&] { summarize_runs({a, far}, {0.5}); }, {"do not overlap"});
  RunSeries back = b;
  back.x[4] = back.x[3];
  expect_refusal([&] { summarize_runs({a, back}, {0.5}); },
                 {"run 1 'b'", "not strictly increasing", "index 4"});
  RunSeries nan = b;
  nan.y[2] = std::numeric_limits<double>::quiet_NaN();
  expect_refusal([&] { summarize_runs({a, nan}, {0.5}); }, {"run 1 'b' y[2]", "NaN"});
  RunSeries unnamed = b;
  unnamed.name.clear();
  unnamed.y.pop_back();
  expect_refusal([&] { summarize_runs({a, a, unnamed}, {0.5}); }, {"run 2 has"});
  expect_refusal([&] { summarize_runs({a, b}, {0.0}); }, {"step"});
  expect_refusal([&] { summarize_runs({a, b}, {0.5, 1.5}); }, {"alpha"});
}

}  // namespace
}  // namespace twin::metrics
