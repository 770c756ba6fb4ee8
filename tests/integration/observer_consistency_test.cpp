// Consistency of the observers (Bar-Shalom, Li, Kirubarajan, Estimation with Applications
// to Tracking and Navigation, sec. 5.4): the truth is what the filter's model says, its
// initial state drawn from the filter's P0 and driven by the filter's own plant noise Q
// (simulate_truth with ProcessNoise); N = 50 Monte Carlo runs of 2 s at 5 ms, encoders
// of sigma 1 deg. Then
//  - the NEES e^T P^-1 e averaged over the runs, at each step, lies in the 95 % band of
//    chi2(N n) / N (n = 2: 1.484 to 2.591; n = 4: 3.255 to 4.821) at about 95 % of the
//    steps, and its average over the steps too;
//  - the NIS averaged over runs and steps lies in its band, chi2(N K m) / (N K);
//  - the normalized innovations' autocorrelation of each run at lags 1 to 10 lies within
//    +-1.96 / sqrt(K) (K samples in the run) at about 95 % of the lags (at least 90 %
//    over all runs and lags).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "twin/models/model_file.hpp"
#include "twin/observer/filter.hpp"
#include "twin/observer/kalman.hpp"
#include "twin/observer/scenario.hpp"

namespace {

using namespace twin;

const int kRuns = 50;
const double kDt = 5e-3, kDuration = 2.0, kPsd = 1.0, kPi = 3.14159265358979323846;

observer::SensorSpec encoder(const char* coord) {
  observer::SensorSpec s;
  s.name = coord;
  s.kind = observer::SensorKind::encoder;
  s.coordinate = coord;
  s.sigma = kPi / 180.0;
  return s;
}

struct Case {
  const char* file;
  std::vector<observer::SensorSpec> sensors;
};

void check(observer::FilterKind kind, const Case& c) {
  auto model = std::make_shared<const mbs::Model>(models::load_model(std::string(TWIN_SOURCE_DIR) + "/examples/models/" + c.file));
  mbs::IntegratorOptions io;
  io.formulation = mbs::Formulation::matrix_r;
  observer::FilterOptions fo;
  fo.integrator = io;
  fo.dt = kDt;
  fo.acceleration_psd = kPsd;
  const int steps = static_cast<int>(std::lround(kDuration / kDt));
  std::vector<double> nees(static_cast<size_t>(steps) + 1, 0.0);
  double nis = 0.0;
  long nis_dof = 0;
  const int lags = 10;
  std::vector<double> acf(lags + 1, 0.0);
  long acf_out = 0, acf_count = 0;
  int n = 0;
  std::string name;
  for (int r = 0; r < kRuns; ++r) {
    auto f = observer::make_filter(kind, model, c.sensors, fo);
    name = f->name();
    const int nz = static_cast<int>(model->independent.size());
    n = 2 * nz;
    observer::ProcessNoise pn;
    pn.acceleration_psd = kPsd;
    pn.initial_sigma = Eigen::VectorXd::Constant(n, 0.02);
    const observer::TruthRun tr = observer::simulate_truth(model, c.sensors, io, kDt, kDuration, 1, 1000 + static_cast<std::uint64_t>(r), pn);
    f->initialize(mbs::Data(*model), pn.initial_sigma);
    const auto& z = f->independent();
    std::vector<double> nu;  // normalized innovations of the first sensor
    for (int i = 1; i <= steps; ++i) {
      f->predict_to(tr.t[static_cast<size_t>(i)]);
      const observer::UpdateOutcome& u = f->correct(tr.readings[static_cast<size_t>(i)]);
      nis += u.nis;
      nis_dof += u.used;
      nu.push_back(u.innovation[0] / std::sqrt(u.innovation_var[0]));
      Eigen::VectorXd e(n);
      for (int k = 0; k < nz; ++k) {
        e[k] = tr.q[static_cast<size_t>(i)][z[static_cast<size_t>(k)]] - f->estimate().q[z[static_cast<size_t>(k)]];
        e[nz + k] = tr.qd[static_cast<size_t>(i)][z[static_cast<size_t>(k)]] - f->estimate().qd[z[static_cast<size_t>(k)]];
      }
      nees[static_cast<size_t>(i)] += e.dot(f->covariance().ldlt().solve(e)) / kRuns;
    }
    ASSERT_EQ(f->counts().covariance_bad, 0) << f->last_problem();
    double c0 = 0.0;
    for (double v : nu) c0 += v * v;
    for (int l = 1; l <= lags; ++l) {
      double cl = 0.0;
      for (size_t k = 0; k + static_cast<size_t>(l) < nu.size(); ++k) cl += nu[k] * nu[k + static_cast<size_t>(l)];
      acf[static_cast<size_t>(l)] += cl / c0 / kRuns;
      acf_out += std::abs(cl / c0) > 1.96 / std::sqrt(static_cast<double>(nu.size()));
      ++acf_count;
    }
  }
  const double lo = observer::chi_square_quantile(0.025, kRuns * n) / kRuns;
  const double hi = observer::chi_square_quantile(0.975, kRuns * n) / kRuns;
  int inside = 0;
  double mean = 0.0;
  for (int i = 1; i <= steps; ++i) {
    inside += nees[static_cast<size_t>(i)] >= lo && nees[static_cast<size_t>(i)] <= hi;
    mean += nees[static_cast<size_t>(i)] / steps;
  }
  const double share = static_cast<double>(inside) / steps;
  const double nis_mean = nis / (static_cast<double>(kRuns) * steps);  // per update
  const double nis_lo = observer::chi_square_quantile(0.025, static_cast<int>(nis_dof)) / (static_cast<double>(kRuns) * steps);
  const double nis_hi = observer::chi_square_quantile(0.975, static_cast<int>(nis_dof)) / (static_cast<double>(kRuns) * steps);
  double acf_worst = 0.0;  // of the run average, for the report
  for (int l = 1; l <= lags; ++l) acf_worst = std::max(acf_worst, std::abs(acf[static_cast<size_t>(l)]));
  const double acf_inside = 1.0 - static_cast<double>(acf_out) / static_cast<double>(acf_count);
  std::printf("%s %s: NEES mean %.3f (band %.3f to %.3f), inside at %.1f %% of the steps; NIS %.3f (band %.3f to %.3f); "
              "innovation autocorrelation at lags 1-10 within +-1.96/sqrt(K) at %.1f %% (run average up to %.4f)\n",
              name.c_str(), c.file, mean, lo, hi, 100.0 * share, nis_mean, nis_lo, nis_hi, 100.0 * acf_inside, acf_worst);
  EXPECT_GT(mean, lo) << name;
  EXPECT_LT(mean, hi) << name;
  EXPECT_GT(share, 0.85) << name;
  EXPECT_GT(nis_mean, nis_lo) << name;
  EXPECT_LT(nis_mean, nis_hi) << name;
  EXPECT_GT(acf_inside, 0.90) << name;
}

class ObserverConsistency : public ::testing::TestWithParam<observer::FilterKind> {};

TEST_P(ObserverConsistency, FourBar) { check(GetParam(), {"four_bar.yaml", {encoder("theta1")}}); }
TEST_P(ObserverConsistency, FiveBar) { check(GetParam(), {"five_bar.yaml", {encoder("theta1"), encoder("theta2")}}); }

INSTANTIATE_TEST_SUITE_P(Filters, ObserverConsistency,
                         ::testing::Values(observer::FilterKind::error_ekf, observer::FilterKind::ekf,
                                           observer::FilterKind::cd_ekf, observer::FilterKind::ukf, observer::FilterKind::ssukf));

}  // namespace
