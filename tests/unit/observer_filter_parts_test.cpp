// The parts the filters share: the Joseph-form update, the covariance checks, the sensor
// models, and the errorEKF's handling of bad measurements.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "twin/models/model_file.hpp"
#include "twin/observer/error_ekf.hpp"
#include "twin/observer/kalman.hpp"
#include "twin/observer/scenario.hpp"
#include "twin/observer/sensor.hpp"
#include "twin/observer/sigma_point_filter.hpp"

namespace {

using namespace twin;

std::shared_ptr<const mbs::Model> four_bar() {
  return std::make_shared<const mbs::Model>(models::load_model(std::string(TWIN_SOURCE_DIR) + "/examples/models/four_bar.yaml"));
}

TEST(KalmanUpdate, JosephFormMatchesTheScalarClosedForm) {
  // x ~ N(0, 4), y = 2 x + v, v ~ N(0, 1): K = 8 / 17, P+ = 4 / 17.
  Eigen::MatrixXd P(1, 1), H(1, 1);
  P << 4.0;
  H << 2.0;
  Eigen::VectorXd r(1), nu(1), dx;
  r << 1.0;
  nu << 3.0;
  observer::UpdateOutcome out;
  ASSERT_TRUE(observer::joseph_update(P, H, r, nu, 0.0, dx, out, nullptr));
  EXPECT_NEAR(dx[0], 3.0 * 8.0 / 17.0, 1e-15);
  EXPECT_NEAR(P(0, 0), 4.0 / 17.0, 1e-15);
  EXPECT_NEAR(out.nis, 9.0 / 17.0, 1e-15);
  EXPECT_EQ(out.used, 1);
}

TEST(KalmanUpdate, GateLeavesOutTheOutlierOnly) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(2, 2), H = Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXd r = Eigen::VectorXd::Ones(2), nu(2), dx;
  nu << 0.5, 100.0;  // NIS 0.125 and 5000
  observer::UpdateOutcome out;
  const double gate = observer::chi_square_quantile(0.9999, 1);
  EXPECT_NEAR(gate, 15.1367, 1e-3);
  ASSERT_TRUE(observer::joseph_update(P, H, r, nu, gate, dx, out, nullptr));
  EXPECT_EQ(out.used, 1);
  EXPECT_EQ(out.gated, 1);
  EXPECT_NEAR(dx[0], 0.25, 1e-15);
  EXPECT_EQ(dx[1], 0.0);
  EXPECT_EQ(P(1, 1), 1.0);
}

TEST(KalmanUpdate, CovarianceCheckNamesWhatIsWrong) {
  Eigen::MatrixXd P(2, 2);
  P << 1.0, 2.0, 2.0, 1.0;  // eigenvalues 3 and -1
  std::string why;
  EXPECT_FALSE(observer::covariance_ok(P, &why));
  EXPECT_NE(why.find("not positive definite"), std::string::npos) << why;
  P << 1.0, 0.1, 0.0, 1.0;
  EXPECT_FALSE(observer::covariance_ok(P, &why));
  EXPECT_NE(why.find("not symmetric"), std::string::npos) << why;
  P << 1.0, 0.1, 0.1, 1.0;
  EXPECT_TRUE(observer::covariance_ok(P, &why));
}

TEST(Sensors, PlanarGyroscopeReadsTheBarsTurnRate) {
  auto m = four_bar();
  mbs::Data d(*m);
  auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
  integ->initialize(d);
  d.qd.setRandom();  // any velocities: the reading is the rate of the crank's direction
  observer::SensorSpec s;
  s.name = "g";
  s.kind = observer::SensorKind::gyroscope;
  s.body = "crank";
  s.sigma = 1e-3;
  const observer::Sensor g(*m, s);
  const int p1 = m->coordinate_index("P1.x");
  const Eigen::Vector2d u = d.q.segment<2>(p1), ud = d.qd.segment<2>(p1);  // crank from the fixed A = 0
  EXPECT_NEAR(g.measure(d), (u.x() * ud.y() - u.y() * ud.x()) / u.squaredNorm(), 1e-14);
  Eigen::VectorXd hq(m->nq), hqd(m->nq), hqdd(m->nq);
  g.gradients(d, hq.data(), hqd.data(), hqdd.data());
  EXPECT_NEAR(hqd[p1], -u.y() / u.squaredNorm(), 1e-9);
  EXPECT_NEAR(hqd[p1 + 1], u.x() / u.squaredNorm(), 1e-9);
}

TEST(Sensors, BadSpecsNameTheSensorAndField) {
  auto m = four_bar();
  observer::SensorSpec s;
  s.name = "wheel_gyro";
  s.kind = observer::SensorKind::gyroscope;
  s.body = "wheel";
  s.sigma = 1e-3;
  try {
    observer::Sensor g(*m, s);
    FAIL() << "accepted an unknown body";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sensor 'wheel_gyro' (gyroscope): unknown body 'wheel'"), std::string::npos) << e.what();
  }
  s.body = "crank";
  s.sigma = -1.0;
  EXPECT_THROW(observer::Sensor(*m, s), std::invalid_argument);
  s.sigma = 1e-3;
  s.model_sigma = std::nan("");
  try {
    observer::Sensor g(*m, s);
    FAIL() << "accepted a NaN model_sigma";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("model_sigma must be >= 0"), std::string::npos) << e.what();
  }
  s.model_sigma = 2e-3;
  EXPECT_NEAR(observer::Sensor(*m, s).filter_sigma(), std::sqrt(5.0) * 1e-3, 1e-15);
  s.model_sigma = 0.0;
  s.kind = observer::SensorKind::encoder;
  s.sigma = 1.0;
  s.coordinate = "theta9";
  EXPECT_THROW(observer::Sensor(*m, s), std::invalid_argument);
}

// The four-bar's crank encoder, sigma 0.01 rad.
observer::SensorSpec crank_encoder() {
  observer::SensorSpec s;
  s.name = "crank";
  s.kind = observer::SensorKind::encoder;
  s.coordinate = "theta1";
  s.sigma = 0.01;
  return s;
}

// The four-bar's errorEKF (or a class derived from it) with its crank encoder, started at
// the model's initial state with these standard deviations of theta1 and its rate.
template <typename Ekf = observer::ErrorEkf>
std::unique_ptr<Ekf> crank_encoder_ekf(const std::shared_ptr<const mbs::Model>& m, double sigma_theta, double sigma_rate) {
  observer::FilterOptions fo;
  fo.integrator.formulation = mbs::Formulation::matrix_r;
  auto ekf = std::make_unique<Ekf>(m, std::vector<observer::SensorSpec>{crank_encoder()}, fo);
  Eigen::VectorXd sigma0(2);
  sigma0 << sigma_theta, sigma_rate;
  ekf->initialize(mbs::Data(*m), sigma0);
  return ekf;
}

TEST(ErrorEkf, NanMeasurementsAreSkippedAndCounted) {
  auto m = four_bar();
  auto owned = crank_encoder_ekf(m, 0.1, 0.1);
  observer::ErrorEkf& ekf = *owned;
  ekf.predict_to(0.01);
  const Eigen::MatrixXd before = ekf.covariance();
  ekf.correct({{0, 0.01, std::numeric_limits<double>::quiet_NaN()}});
  EXPECT_EQ(ekf.counts().not_finite, 1);
  EXPECT_EQ(ekf.counts().updates, 0);
  EXPECT_EQ(ekf.covariance(), before);
  ekf.correct({{0, 0.01, ekf.estimate().q[m->coordinate_index("theta1")] + 0.005}});
  EXPECT_EQ(ekf.counts().updates, 1);
  EXPECT_LT(ekf.covariance()(0, 0), before(0, 0));
  EXPECT_THROW(ekf.correct({{3, 0.01, 0.0}}), std::invalid_argument);
}

TEST(ErrorEkf, StandardDeviationsOfDependentCoordinatesAndOfFunctionsOfTheState) {
  // The four-bar's one degree of freedom theta1: every coordinate's standard deviation is
  // |dq/dtheta1| sigma(theta1), and std_of of a coordinate equals it; the independent one's
  // is P's own; a velocity's is |dq/dtheta1| sigma(theta1 rate).
  auto m = four_bar();
  auto owned = crank_encoder_ekf(m, 0.1, 0.2);
  observer::ErrorEkf& ekf = *owned;
  ekf.predict_to(0.01);
  ekf.correct({{0, 0.01, ekf.estimate().q[m->coordinate_index("theta1")] + 0.005}});
  Eigen::VectorXd q_std, qd_std;
  ekf.coordinate_std(q_std, qd_std);
  const int th = m->coordinate_index("theta1");
  const Eigen::MatrixXd& P = ekf.covariance();
  EXPECT_NEAR(q_std[th], std::sqrt(P(0, 0)), 1e-12);
  EXPECT_NEAR(qd_std[th], std::sqrt(P(1, 1)), 1e-12);
  for (int c = 0; c < m->nq; ++c) {
    const std::vector<double> f = ekf.std_of([c](const mbs::Data& d) { return std::vector<double>{d.q[c], d.qd[c]}; });
    EXPECT_NEAR(f[0], q_std[c], 1e-6 * std::max(1e-3, q_std[c])) << m->coords[static_cast<size_t>(c)].name;
    EXPECT_NEAR(f[1], qd_std[c], 1e-6 * std::max(1e-3, qd_std[c])) << m->coords[static_cast<size_t>(c)].name;
  }
  // A dependent coordinate moves with theta1 (a point of the coupler), so it has a
  // standard deviation of its own, not NaN or zero.
  int dependent_moving = 0;
  for (int c = 0; c < m->nq; ++c)
    if (c != th && q_std[c] > 1e-6) ++dependent_moving;
  EXPECT_GE(dependent_moving, 2);
}

// The errorEKF leaves a small correction's dependent coordinates to first order until the
// estimate is read (Filter::estimate()): what it reads is on the constraints, positions and
// velocities, and reading it does not change the filter's course: two filters on the same
// readings, one read after every correction and one never, end bit for bit alike.
TEST(ErrorEkf, ReadingTheEstimateFindsItConsistentAndLeavesTheFilterAlone) {
  auto m = four_bar();
  mbs::IntegratorOptions io;
  io.formulation = mbs::Formulation::matrix_r;
  const observer::TruthRun tr = observer::simulate_truth(m, {crank_encoder()}, io, 5e-3, 2.0, 1, 11);
  // (The unread one shows its own state: d_ as the corrections leave it.)
  struct Unread : observer::ErrorEkf {
    using observer::ErrorEkf::ErrorEkf;
    const mbs::Data& own_state() const { return d_; }
  };
  auto read = crank_encoder_ekf(m, 0.05, 0.1);
  auto unread = crank_encoder_ekf<Unread>(m, 0.05, 0.1);
  double worst_position = 0.0, worst_velocity = 0.0, own_velocity = 0.0;
  for (size_t i = 1; i < tr.t.size(); ++i) {
    for (observer::Filter* f : {static_cast<observer::Filter*>(read.get()), static_cast<observer::Filter*>(unread.get())}) {
      f->predict_to(tr.t[i]);
      f->correct(tr.readings[i]);
    }
    const mbs::Data& e = read->estimate();
    const mbs::ConstraintViolation v = mbs::constraint_violation(*m, e);
    worst_position = std::max(worst_position, v.position);
    worst_velocity = std::max(worst_velocity, v.velocity);
    own_velocity = std::max(own_velocity, mbs::constraint_violation(*m, unread->own_state()).velocity);
  }
  EXPECT_EQ(read->counts().updates, unread->counts().updates);
  EXPECT_GT(read->counts().updates, 300);
  // (Both kinds: the four-bar's corrections at 5 ms move its links by more than kDeferMove
  // in 3 of 4 updates, which take the exact path.)
  EXPECT_GT(unread->counts().deferred, 20);
  EXPECT_LT(unread->counts().deferred, read->counts().updates);
  // (Velocities: one least-squares correction with G from the start of the position
  // problem, as the corrections always made them, leaves O(moved^2 |qd|); the four-bar's
  // corrections move it up to 5e-6: 5e-10 at |qd| 0.5 rad/s. A state moved to first order
  // only is off by O(dz |qd|): the unread filter's own state.)
  EXPECT_LT(worst_position, 1e-12);
  EXPECT_LT(worst_velocity, 1e-8);
  EXPECT_GT(own_velocity, 100.0 * worst_velocity);
  std::printf("velocity constraints: read estimate %.2g, the filter's own state %.2g\n", worst_velocity, own_velocity);
  const mbs::Data& a = read->estimate();
  const mbs::Data& b = unread->estimate();
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.qd, b.qd);
  EXPECT_EQ(read->covariance(), unread->covariance());
}

// A deferred correction whose state does not assemble (here: made so by hand) is refused
// when that shows: the estimate reads as the one before it, and the next prediction goes
// back to that state and covariance and counts the correction refused.
TEST(ErrorEkf, ADeferredCorrectionThatDoesNotAssembleIsRefused) {
  struct Breakable : observer::ErrorEkf {
    using observer::ErrorEkf::ErrorEkf;
    void break_state() { d_.q.setConstant(std::numeric_limits<double>::quiet_NaN()); }
  };
  auto m = four_bar();
  auto f = crank_encoder_ekf<Breakable>(m, 0.05, 0.1);
  const int th = m->coordinate_index("theta1");
  f->predict_to(0.005);
  const mbs::Data before = f->estimate();
  const Eigen::MatrixXd P_before = f->covariance();
  f->correct({{0, 0.005, before.q[th] + 1e-4}});  // (a small correction: deferred)
  ASSERT_EQ(f->counts().deferred, 1);
  ASSERT_EQ(f->counts().updates, 1);
  f->break_state();
  EXPECT_EQ(f->estimate().q, before.q);  // (the estimate before the correction)
  f->predict_to(0.010);
  EXPECT_EQ(f->counts().failed, 1);
  EXPECT_EQ(f->counts().updates, 0);
  EXPECT_EQ(f->counts().deferred, 0);
  EXPECT_NE(f->last_problem().find("correction refused"), std::string::npos) << f->last_problem();
  EXPECT_NEAR(f->time(), 0.010, 1e-12);
  EXPECT_TRUE(f->estimate().q.allFinite());
  // (The prediction went on from the state and covariance before the correction.)
  EXPECT_GT(f->covariance()(0, 0), P_before(0, 0));
  // Unread, the step from it fails, and the prediction refuses it and steps again.
  const mbs::Data second = f->estimate();
  f->correct({{0, 0.010, second.q[th] + 1e-4}});
  ASSERT_EQ(f->counts().deferred, 1);
  f->break_state();
  f->predict_to(0.015);
  EXPECT_EQ(f->counts().failed, 2);
  EXPECT_EQ(f->counts().updates, 0);
  EXPECT_NEAR(f->time(), 0.015, 1e-12);
  EXPECT_TRUE(f->estimate().q.allFinite());
}

TEST(ErrorEkf, RefusesAFormulationWithoutIndependentCoordinates) {
  auto m = four_bar();
  observer::FilterOptions fo;
  fo.integrator.formulation = mbs::Formulation::ali3p;
  EXPECT_THROW(observer::ErrorEkf(m, std::vector<observer::SensorSpec>{}, fo), std::invalid_argument);
}

}  // namespace

namespace {

// Both sets reproduce a mean and a covariance exactly: sum wm U_i = 0, sum wc U_i U_i^T = I.
TEST(SigmaPoints, ReproduceMeanAndCovarianceExactly) {
  for (auto kind : {twin::observer::SigmaPoints::symmetric, twin::observer::SigmaPoints::spherical_simplex})
    for (int L : {1, 2, 4, 7}) {
      Eigen::MatrixXd U;
      Eigen::VectorXd wm, wc;
      twin::observer::unit_sigma_points(kind, L, 0.5, U, wm, wc);
      EXPECT_EQ(U.cols(), kind == twin::observer::SigmaPoints::symmetric ? 2 * L + 1 : L + 2);
      EXPECT_NEAR(wm.sum(), 1.0, 1e-15);
      EXPECT_LT((U * wm).norm(), 1e-14) << L;
      EXPECT_LT((U * wc.asDiagonal() * U.transpose() - Eigen::MatrixXd::Identity(L, L)).norm(), 1e-13) << L;
    }
}

}  // namespace
