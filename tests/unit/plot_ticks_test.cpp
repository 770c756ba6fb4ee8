// Tick selection: 1-2-5 steps on linear axes, decades (and their fallbacks) on log axes,
// labels.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "twin/plot/ticks.hpp"

namespace twin::plot {
namespace {

void expect_values(const std::vector<double>& got, const std::vector<double>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-12 * std::max(1.0, std::abs(want[i]))) << i;
}

TEST(plot_ticks, NiceSteps) {
  EXPECT_DOUBLE_EQ(nice_step(0.13), 0.2);
  EXPECT_DOUBLE_EQ(nice_step(0.2), 0.2);
  EXPECT_DOUBLE_EQ(nice_step(3.0), 5.0);
  EXPECT_DOUBLE_EQ(nice_step(7.0), 10.0);
  EXPECT_DOUBLE_EQ(nice_step(1.0), 1.0);
  EXPECT_DOUBLE_EQ(nice_step(1200.0), 2000.0);
  EXPECT_THROW(nice_step(0.0), std::invalid_argument);
}

TEST(plot_ticks, LinearRanges) {
  const Ticks a = linear_ticks(0.0, 10.0, 5);
  expect_values(a.major, {0, 2, 4, 6, 8, 10});
  EXPECT_EQ(a.labels, (std::vector<std::string>{"0", "2", "4", "6", "8", "10"}));
  const Ticks b = linear_ticks(-0.13, 0.92, 6);  // raw 0.175 -> 0.2
  expect_values(b.major, {0.0, 0.2, 0.4, 0.6, 0.8});
  EXPECT_EQ(b.labels.front(), "0");
  EXPECT_EQ(b.labels[1], "0.2");
  const Ticks c = linear_ticks(0.0, 0.3, 6);  // raw 0.05
  expect_values(c.major, {0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3});
  EXPECT_EQ(c.labels[3], "0.15");
  EXPECT_EQ(c.labels[6], "0.30");
  const Ticks d = linear_ticks(-3.7, -1.2, 5);  // raw 0.5
  expect_values(d.major, {-3.5, -3.0, -2.5, -2.0, -1.5});
  EXPECT_EQ(d.labels.front(), "-3.5");
  const Ticks e = linear_ticks(2e6, 9e6, 4);
  EXPECT_EQ(e.labels.front(), "2e+06");
  for (double v : linear_ticks(-1.0, 1.0, 7).major) EXPECT_FALSE(std::signbit(v) && v == 0.0);
  EXPECT_THROW(linear_ticks(1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(linear_ticks(0.0, NAN), std::invalid_argument);
}

TEST(plot_ticks, LogDecades) {
  const Ticks a = log_ticks(0.5, 250.0);
  expect_values(a.major, {1.0, 10.0, 100.0});
  EXPECT_EQ(a.labels, (std::vector<std::string>{"1", "10", "100"}));
  // Minor ticks 2..9 x 10^k inside the range: 0.5..0.9 (5), 2..9 (8), 20..90 (8), 200 (1).
  EXPECT_EQ(a.minor.size(), 22u);
  EXPECT_NEAR(a.minor.front(), 0.5, 1e-15);
  EXPECT_NEAR(a.minor.back(), 200.0, 1e-12);
  const Ticks b = log_ticks(1e-3, 1e1);
  EXPECT_EQ(b.labels, (std::vector<std::string>{"0.001", "0.01", "0.1", "1", "10"}));
  // Many decades: every m-th, no minors.
  const Ticks c = log_ticks(1e-12, 1e12, 6);
  EXPECT_LE(c.major.size(), 7u);
  EXPECT_GE(c.major.size(), 4u);
  EXPECT_TRUE(c.minor.empty());
  EXPECT_EQ(c.labels.front(), "1e-12");
}

TEST(plot_ticks, LogFallbacksForNarrowRanges) {
  // One decade inside: 1-2-5.
  const Ticks a = log_ticks(4.0, 60.0);
  expect_values(a.major, {5.0, 10.0, 20.0, 50.0});
  // No 1-2-5 value twice inside: linear ticks.
  const Ticks b = log_ticks(3.0, 4.5, 5);
  expect_values(b.major, {3.0, 3.5, 4.0, 4.5});
  EXPECT_THROW(log_ticks(0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(log_ticks(-1.0, 1.0), std::invalid_argument);
}

TEST(plot_ticks, LogLabels) {
  EXPECT_EQ(format_log_tick(1e-4), "0.0001");
  EXPECT_EQ(format_log_tick(1e-5), "1e-05");
  EXPECT_EQ(format_log_tick(1e4), "10000");
  EXPECT_EQ(format_log_tick(1e5), "1e+05");
  EXPECT_EQ(format_log_tick(0.02), "0.02");
  EXPECT_EQ(format_log_tick(500.0), "500");
}

}  // namespace
}  // namespace twin::plot
