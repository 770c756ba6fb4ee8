// PairAccumulator (services/monitor/channel_metrics.hpp): the streaming validation of a
// pair equals compare_series whatever the interleaving of measured and model samples (the
// same doubles), equals interpolate-then-compare on whole arrays to round-off, and holds
// only the samples the other side has not caught up with.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <limits>
#include <random>

#include "services/monitor/channel_metrics.hpp"

using namespace twin::monitor;
namespace m = twin::metrics;

namespace {

constexpr std::int64_t kT0 = 1'700'000'000'000'000'000;

// Measured at 1 kHz for 20 s; model at 300 Hz, 1.05 x and 2 ms late, from 1.0001 ms
// after the first measured sample to 1 ms before the last (inside one model step).
void series(TimedSeries& meas, TimedSeries& model) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.05);
  for (int i = 0; i < 20000; ++i) {
    const double t = i * 1e-3;
    meas.t_ns.push_back(kT0 + static_cast<std::int64_t>(i) * 1'000'000);
    meas.v.push_back(9.81 + std::sin(2 * std::numbers::pi * 2 * t) + g(rng));
  }
  for (std::int64_t k = 0;; ++k) {
    const std::int64_t t = kT0 + 1'000'100 + k * 3'333'333;
    if (t > meas.t_ns.back() - 1'000'000) break;
    const double u = static_cast<double>(t - kT0) * 1e-9 - 0.002;
    model.t_ns.push_back(t);
    model.v.push_back(1.05 * (9.81 + std::sin(2 * std::numbers::pi * 2 * u)));
  }
}

void expect_same(const m::ValidationMetrics& a, const m::ValidationMetrics& b) {
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.rmse, b.rmse);
  EXPECT_EQ(a.nrmse, b.nrmse);
  EXPECT_EQ(a.theil_u, b.theil_u);
  EXPECT_EQ(a.theil_uc, b.theil_uc);
  EXPECT_EQ(a.sg_magnitude, b.sg_magnitude);
  EXPECT_EQ(a.sg_phase, b.sg_phase);
  EXPECT_EQ(a.russell_comprehensive, b.russell_comprehensive);
  EXPECT_EQ(a.pearson_r, b.pearson_r);
  EXPECT_EQ(a.max_abs_error, b.max_abs_error);
}

}  // namespace

TEST(MonitorPairs, StreamingEqualsWholeSeriesWhateverTheInterleaving) {
  TimedSeries meas, model;
  series(meas, model);
  const m::CompareOptions opt{};
  const PairResult whole = compare_series(meas, model, std::nullopt, std::nullopt, true, opt);
  EXPECT_EQ(whole.metrics.samples, meas.t_ns.size());  // the ends are held within one model step
  // Against interpolate-then-compare on arrays (the definition): round-off only.
  std::vector<double> ts, tm;
  for (auto t : meas.t_ns) ts.push_back(static_cast<double>(t - kT0) * 1e-9);
  for (auto t : model.t_ns) tm.push_back(static_cast<double>(t - kT0) * 1e-9);
  const double step = (tm.back() - tm.front()) / static_cast<double>(tm.size() - 1);
  const auto ref = m::compare(meas.v, m::resample_linear(tm, model.v, ts, step), opt);
  EXPECT_NEAR(whole.metrics.rmse, ref.rmse, 1e-12 * ref.rmse);
  EXPECT_NEAR(whole.metrics.theil_u, ref.theil_u, 1e-12 * ref.theil_u);
  EXPECT_NEAR(whole.metrics.sg_magnitude, ref.sg_magnitude, 1e-12);
  EXPECT_NEAR(whole.metrics.sg_phase, ref.sg_phase, 1e-12);
  EXPECT_NEAR(whole.metrics.pearson_r, ref.pearson_r, 1e-12);
  EXPECT_EQ(whole.t_s.size(), meas.t_ns.size());
  for (std::size_t i = 1; i < whole.t_s.size(); ++i) ASSERT_LT(whole.t_s[i - 1], whole.t_s[i]);

  // Live-like interleavings: model first, measured in 20 ms batches with the model lagging
  // or leading by a batch, one sample each.
  for (int mode = 0; mode < 3; ++mode) {
    PairAccumulator acc;
    std::size_t i = 0, k = 0, max_held = 0;
    while (i < meas.t_ns.size() || k < model.t_ns.size()) {
      const std::int64_t lead = mode == 0 ? 20'000'000 : (mode == 1 ? -20'000'000 : 0);
      const std::int64_t now = i < meas.t_ns.size() ? meas.t_ns[i] : std::numeric_limits<std::int64_t>::max();
      if (k < model.t_ns.size() && (i >= meas.t_ns.size() || model.t_ns[k] <= now + lead)) {
        acc.add_model(model.t_ns[k], model.v[k]);
        ++k;
      } else {
        acc.add_measured(meas.t_ns[i], meas.v[i]);
        ++i;
      }
      max_held = std::max(max_held, acc.held_samples());
      if (i == 10000 && k > 10) {
        const auto run = acc.running(opt);
        EXPECT_LT(run.metrics.samples, 10000u);
      }
    }
    expect_same(acc.complete(opt).metrics, whole.metrics);
    EXPECT_LT(max_held, 100u) << "mode " << mode;  // bounded by the 20 ms lag, not the 20 s
  }
}

TEST(MonitorPairs, RunningUsesCoveredInstantsAndCompleteRefusesAShortModel) {
  TimedSeries meas, model;
  series(meas, model);
  const m::CompareOptions opt{};
  const auto run = compare_series(meas, model, std::nullopt, std::nullopt, false, opt);
  std::size_t covered = 0;
  for (auto t : meas.t_ns) covered += t >= model.t_ns.front() && t <= model.t_ns.back();
  EXPECT_EQ(run.metrics.samples, covered);
  EXPECT_EQ(covered, meas.t_ns.size() - 4);  // 0 and 1 ms before the model, 19.998 and 19.999 s after
  TimedSeries half = model;
  half.t_ns.resize(model.t_ns.size() / 2);
  half.v.resize(model.v.size() / 2);
  EXPECT_THROW(compare_series(meas, half, std::nullopt, std::nullopt, true, opt), std::invalid_argument);
  EXPECT_NO_THROW(compare_series(meas, half, std::nullopt, std::nullopt, false, opt));
  // from/to select measured instants.
  const auto part = compare_series(meas, model, kT0 + 5'000'000'000, kT0 + 6'000'000'000, true, opt);
  EXPECT_EQ(part.metrics.samples, 1001u);
  EXPECT_EQ(part.from_ns, kT0 + 5'000'000'000);
  EXPECT_EQ(part.to_ns, kT0 + 6'000'000'000);
}

TEST(MonitorPairs, CompleteAgainstALiveTwinLeavesOutWhatItsStatesDoNotCover) {
  // A live twin's states end at its last sensor sample; the measured channel goes on. The
  // final summary compares the covered instants and counts the rest, instead of refusing.
  TimedSeries meas, model;
  series(meas, model);
  TimedSeries half = model;
  half.t_ns.resize(model.t_ns.size() / 2);
  half.v.resize(model.v.size() / 2);
  PairAccumulator acc(std::nullopt, std::nullopt, /*keep_series=*/false);
  for (std::size_t i = 0; i < meas.t_ns.size(); ++i) acc.add_measured(meas.t_ns[i], meas.v[i]);
  for (std::size_t i = 0; i < half.t_ns.size(); ++i) acc.add_model(half.t_ns[i], half.v[i]);
  const m::CompareOptions opt{};
  EXPECT_THROW(acc.complete(opt), std::invalid_argument);
  const PairResult clipped = acc.complete(opt, /*clip_to_model=*/true);
  const PairResult running = acc.running(opt);
  EXPECT_GT(clipped.outside_model, meas.t_ns.size() / 3);
  EXPECT_EQ(clipped.metrics.samples + clipped.outside_model, meas.t_ns.size());
  // (The covered instants, and those within one model step of its ends.)
  EXPECT_GE(clipped.metrics.samples, running.metrics.samples);
  EXPECT_LE(clipped.metrics.samples, running.metrics.samples + 8);
}
