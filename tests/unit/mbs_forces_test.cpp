// Force elements: tangents against central differences, energy gradients, known values.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "twin/mbs/force_outputs.hpp"
#include "twin/mbs/forces.hpp"
#include "twin/mbs/integrator.hpp"

namespace twin::mbs {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A state of a model: q, qd, inputs, and the context pointing at them.
struct State {
  Eigen::VectorXd q, qd, in;
  double t = 0.0;
  EvalContext ctx() const {
    EvalContext x;
    x.t = t;
    x.q = q.data();
    x.qd = qd.data();
    x.input_value = in.size() ? in.data() : nullptr;
    return x;
  }
};

struct Result {
  Eigen::VectorXd Q;
  RowMat K, C;
};

Result eval(const Force& f, const State& s, bool tangents = true) {
  const int n = f.cols();
  Result r{Eigen::VectorXd::Zero(n), RowMat::Zero(n, n), RowMat::Zero(n, n)};
  f.evaluate(s.ctx(), r.Q.data(), tangents ? r.K.data() : nullptr,
             tangents ? r.C.data() : nullptr);
  return r;
}

// q0 perturbed by +-spread, qd uniform in +-vmax (seeded: reproducible).
State random_state(const Model& m, unsigned seed, double spread = 0.05, double vmax = 1.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  for (int i = 0; i < m.nq; ++i) {
    s.q[i] += spread * u(rng);
    s.qd[i] = vmax * u(rng);
  }
  return s;
}

double max_abs(const RowMat& a) { return a.size() ? a.cwiseAbs().maxCoeff() : 0.0; }

// K = -dQ/dq and C = -dQ/dqd against central differences over the force's dofs.
void expect_tangents(const Force& f, const State& s, double rel = 1e-6) {
  const Result r = eval(f, s);
  const int n = f.cols();
  RowMat Kfd(n, n), Cfd(n, n);
  for (int j = 0; j < n; ++j) {
    const int g = f.dofs()[j];
    for (int which = 0; which < 2; ++which) {
      State p = s, m = s;
      Eigen::VectorXd& vp = which ? p.qd : p.q;
      Eigen::VectorXd& vm = which ? m.qd : m.q;
      const double h = 1e-6 * std::max(1.0, std::abs(vp[g]));
      vp[g] += h;
      vm[g] -= h;
      const Eigen::VectorXd dQ = (eval(f, p, false).Q - eval(f, m, false).Q) / (2.0 * h);
      (which ? Cfd : Kfd).col(j) = -dQ;
    }
  }
  const double ks = std::max(max_abs(Kfd), max_abs(r.K)), cs = std::max(max_abs(Cfd), max_abs(r.C));
  EXPECT_LE(max_abs(r.K - Kfd), rel * ks + 1e-9) << f.label() << "\nK\n" << r.K << "\nK fd\n" << Kfd;
  EXPECT_LE(max_abs(r.C - Cfd), rel * cs + 1e-9) << f.label() << "\nC\n" << r.C << "\nC fd\n" << Cfd;
}

// At zero velocity (no damping), Q = -grad V.
void expect_conservative(const Force& f, State s, double rel = 1e-6) {
  s.qd.setZero();
  const Result r = eval(f, s, false);
  Eigen::VectorXd g(f.cols());
  for (int j = 0; j < f.cols(); ++j) {
    const int k = f.dofs()[j];
    State p = s, m = s;
    const double h = 1e-6 * std::max(1.0, std::abs(s.q[k]));
    p.q[k] += h;
    m.q[k] -= h;
    g[j] = (f.potential_energy(p.ctx()) - f.potential_energy(m.ctx())) / (2.0 * h);
  }
  EXPECT_LE((r.Q + g).cwiseAbs().maxCoeff(), rel * std::max(1.0, r.Q.cwiseAbs().maxCoeff()))
      << f.label() << "\nQ " << r.Q.transpose() << "\n-dV " << -g.transpose();
}

// Q of a force at a state, scattered to the full q (for checks by coordinate).
Eigen::VectorXd global_q(const Force& f, const State& s, const Model& m) {
  const Result r = eval(f, s, false);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(m.nq);
  for (int j = 0; j < f.cols(); ++j) out[f.dofs()[j]] += r.Q[j];
  return out;
}

Table table(std::vector<double> x, std::vector<double> y) {
  return Table{std::move(x), std::move(y)};
}

// --- tables ------------------------------------------------------------------------------
TEST(MbsForces, TableInterpolatesExtrapolatesAndIntegrates) {
  const Table t = table({-1.0, 0.0, 2.0}, {-3.0, 0.0, 1.0});
  EXPECT_DOUBLE_EQ(t(-0.5), -1.5);
  EXPECT_DOUBLE_EQ(t(1.0), 0.5);
  EXPECT_DOUBLE_EQ(t(4.0), 2.0);    // end slope 0.5
  EXPECT_DOUBLE_EQ(t(-2.0), -6.0);  // first slope 3
  EXPECT_DOUBLE_EQ(t.slope(-2.0), 3.0);
  EXPECT_DOUBLE_EQ(t.slope(1.0), 0.5);
  EXPECT_DOUBLE_EQ(t.slope(0.0), 0.5);  // a breakpoint takes the right segment
  // The integral from -2 to 3, one trapezoid per piece (the ends extrapolated).
  const double i1 = 0.5 * (-6.0 + -3.0) * 1.0;  // -2..-1
  const double i2 = 0.5 * (-3.0 + 0.0) * 1.0;   // -1..0
  const double i3 = 0.5 * (0.0 + 1.0) * 2.0;    // 0..2
  const double i4 = 0.5 * (1.0 + 1.5) * 1.0;    // 2..3
  EXPECT_NEAR(t.integral(-2.0, 3.0), i1 + i2 + i3 + i4, 1e-14);
  EXPECT_NEAR(t.integral(3.0, -2.0), -(i1 + i2 + i3 + i4), 1e-14);
  EXPECT_NEAR(t.integral(0.5, 1.5), 0.5 * (0.25 + 0.75), 1e-14);
  EXPECT_NO_THROW(t.validate("t"));
  EXPECT_THROW(table({0.0, 0.0}, {1.0, 2.0}).validate("t"), ModelError);
  EXPECT_THROW(table({1.0, 0.0}, {1.0, 2.0}).validate("t"), ModelError);
  EXPECT_THROW(table({0.0, 1.0}, {1.0}).validate("t"), ModelError);
  EXPECT_THROW(table({0.0}, {1.0}).validate("t"), ModelError);
}

// --- spring-damper -----------------------------------------------------------------------
TEST(MbsForces, SpringStretchedOneCentimetrePullsTenNewtons) {
  ModelBuilder b("t", 2);
  auto a = b.add_point("A", {0.0, 0.0, 0.0}, true);
  auto p = b.add_point("P", {0.11, 0.0, 0.0});
  b.add_point_mass(p, 1.0);
  SpringDamperSpec s;
  s.stiffness = 1000.0;
  s.free_length = 0.10;
  add_spring_damper(b, "k", VecExpr::point(a), VecExpr::point(p), s);
  Model m = b.build();
  ASSERT_EQ(m.forces.size(), 1u);
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  const Eigen::VectorXd Q = global_q(*m.forces[0], st, m);
  EXPECT_NEAR(Q[0], -10.0, 1e-9);  // P pulled back towards A
  EXPECT_NEAR(Q[1], 0.0, 1e-12);
  EXPECT_NEAR(m.forces[0]->potential_energy(st.ctx()), 0.5 * 1000.0 * 1e-4, 1e-12);
  EXPECT_EQ(m.forces[0]->label(), "k");
}

TEST(MbsForces, SpringDamperPlanarTangentsAndEnergy) {
  ModelBuilder b("t", 2);
  auto a = b.add_point("A", {0.0, 0.1, 0.0});
  auto p = b.add_point("P", {0.3, 0.4, 0.0});
  b.add_point_mass(a, 1.0);
  b.add_point_mass(p, 1.0);
  SpringDamperSpec lin;
  lin.stiffness = 2000.0;
  lin.damping = 30.0;
  lin.preload = 50.0;  // free length: NaN, the initial length
  add_spring_damper(b, "linear", VecExpr::point(a), VecExpr::point(p), lin);
  SpringDamperSpec tab;
  tab.free_length = 0.35;
  tab.force_of_deflection = table({-0.1, 0.0, 0.05, 0.2}, {-500.0, 0.0, 80.0, 900.0});
  tab.force_of_rate = table({-1.0, 0.0, 1.0}, {-10.0, 0.0, 40.0});
  add_spring_damper(b, "table", VecExpr::point(a), VecExpr::point(p), tab);
  Model m = b.build();
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const State s = random_state(m, seed);
    for (const auto& f : m.forces) {
      expect_tangents(*f, s);
      expect_conservative(*f, s);
      EXPECT_GE(f->dissipated_power(s.ctx()), 0.0);
    }
  }
  // At the initial length only the preload acts, and the damping force is c * Ldot.
  State s{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  const Vec3 d(0.3, 0.3, 0.0);
  const Vec3 n = d.normalized();
  s.qd.segment<2>(2) = 0.2 * n.head<2>();  // P moves away at 0.2 m/s
  const Eigen::VectorXd Q = global_q(*m.forces[0], s, m);
  EXPECT_NEAR(Q.segment<2>(2).dot(n.head<2>()), -(50.0 + 30.0 * 0.2), 1e-9);
  EXPECT_NEAR(Q.segment<2>(0).dot(n.head<2>()), 50.0 + 30.0 * 0.2, 1e-9);
  EXPECT_NEAR(m.forces[0]->dissipated_power(s.ctx()), 30.0 * 0.04, 1e-12);
}

TEST(MbsForces, SpringDamperSpatialBetweenBodyPointAndGround) {
  ModelBuilder b("t", 3);
  auto o = b.add_point("O", {0.1, 0.2, 0.3});
  auto u = b.add_vector("u", {1, 0, 0});
  auto v = b.add_vector("v", {0, 1, 0});
  auto w = b.add_vector("w", {0, 0, 1});
  const int body = b.add_spatial_body("B", {o}, {u, v, w}, 2.0, {0.1, 0.2, 0.3},
                                      Mat3::Identity() * 0.01);
  auto g = b.add_point("G", {-0.2, 0.5, 1.0}, true);
  SpringDamperSpec s;
  s.stiffness = 500.0;
  s.damping = 5.0;
  s.free_length = 0.5;
  add_spring_damper(b, "k", VecExpr::point(g), b.body_point(body, {0.4, 0.1, 0.5}), s);
  Model m = b.build();
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const State st = random_state(m, seed);
    expect_tangents(*m.forces[0], st);
    expect_conservative(*m.forces[0], st);
  }
}

TEST(MbsForces, SpringDamperRejectsCoincidentPoints) {
  ModelBuilder b("t", 2);
  auto a = b.add_point("A", {0.2, 0.1, 0.0});
  auto p = b.add_point("P", {0.2, 0.1, 0.0});
  SpringDamperSpec s;
  s.stiffness = 1.0;
  EXPECT_THROW(add_spring_damper(b, "k", VecExpr::point(a), VecExpr::point(p), s), ModelError);
  s.force_of_deflection = table({1.0, 0.0}, {0.0, 1.0});
  auto q = b.add_point("Q", {1.0, 0.1, 0.0});
  EXPECT_THROW(add_spring_damper(b, "k", VecExpr::point(a), VecExpr::point(q), s), ModelError);
}

// --- coordinate spring-damper --------------------------------------------------------------
// What the springs report (Force::report, ForceOutputs): length, deflection from the free
// length, its rate and the tension, named <label>.<quantity> with their units.
TEST(MbsForces, SpringsReportTheirDeflectionRateAndForce) {
  ModelBuilder b("t", 2);
  auto a = b.add_point("A", {0.0, 0.0, 0.0}, true);
  auto p = b.add_point("P", {0.11, 0.0, 0.0});
  b.add_point_mass(p, 1.0);
  SpringDamperSpec s;
  s.stiffness = 1000.0;
  s.damping = 20.0;
  s.free_length = 0.10;
  s.preload = 5.0;
  add_spring_damper(b, "k", VecExpr::point(a), VecExpr::point(p), s);
  const CoordId th = b.add_angle("theta", VecExpr::fixed({1, 0, 0}), VecExpr::diff(p, a), 0.0);
  SpringDamperSpec r;
  r.stiffness = 40.0;
  r.free_length = 0.1;
  add_coordinate_spring_damper(b, "rot", th, r);
  const Model m = b.build();
  const ForceOutputs out(m);
  ASSERT_EQ(out.names(), (std::vector<std::string>{"k.length", "k.deflection", "k.rate", "k.force", "rot.deflection", "rot.rate", "rot.force"}));
  EXPECT_EQ(out.units(), (std::vector<std::string>{"m", "m", "m/s", "N", "rad", "rad/s", "N*m"}));
  Data d(m);
  d.qd[m.coordinate_index("P.x")] = 0.5;  // stretching at 0.5 m/s
  d.q[th.index] = 0.3;
  d.qd[th.index] = -2.0;
  std::vector<double> v(out.size());
  out.read(d, v.data());
  EXPECT_NEAR(v[0], 0.11, 1e-12);
  EXPECT_NEAR(v[1], 0.01, 1e-12);
  EXPECT_NEAR(v[2], 0.5, 1e-12);
  EXPECT_NEAR(v[3], 5.0 + 1000.0 * 0.01 + 20.0 * 0.5, 1e-9);
  // (The force the spring reports is the one it applies: -Q on P along the line.)
  State st{d.q, d.qd, {}};
  EXPECT_NEAR(global_q(*m.forces[0], st, m)[m.coordinate_index("P.x")], -v[3], 1e-9);
  EXPECT_NEAR(v[4], 0.2, 1e-12);
  EXPECT_NEAR(v[5], -2.0, 1e-12);
  EXPECT_NEAR(v[6], 40.0 * 0.2, 1e-12);
}

TEST(MbsForces, CoordinateSpringDamperLawTangentsAndEnergy) {
  ModelBuilder b("t", 2);
  auto o = b.add_point("O", {0.0, 0.0, 0.0}, true);
  auto p = b.add_point("P", {0.5, 0.0, 0.0});
  b.add_bar("bar", o, p, 1.0);
  const CoordId th = b.add_angle("theta", VecExpr::fixed({1, 0, 0}), VecExpr::diff(p, o), 0.0);
  SpringDamperSpec s;
  s.stiffness = 40.0;  // N m/rad
  s.damping = 2.0;
  s.free_length = 0.1;  // rad
  s.preload = 3.0;
  add_coordinate_spring_damper(b, "rot", th, s);
  SpringDamperSpec t;
  t.free_length = 0.0;
  t.force_of_deflection = table({-0.2, 0.0, 0.3}, {-10.0, 0.0, 30.0});
  add_coordinate_spring_damper(b, "px", b.point_coord(p, 0), t);
  Model m = b.build();
  ASSERT_EQ(m.forces.size(), 2u);
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  st.q[th.index] = 0.3;
  st.qd[th.index] = -0.5;
  EXPECT_NEAR(global_q(*m.forces[0], st, m)[th.index], -40.0 * 0.2 + 2.0 * 0.5 - 3.0, 1e-12);
  EXPECT_NEAR(m.forces[0]->potential_energy(st.ctx()), 0.5 * 40.0 * 0.04 + 3.0 * 0.2, 1e-12);
  EXPECT_NEAR(m.forces[0]->dissipated_power(st.ctx()), 2.0 * 0.25, 1e-12);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const State r = random_state(m, seed, 0.1);
    for (const auto& f : m.forces) {
      expect_tangents(*f, r);
      expect_conservative(*f, r);
    }
  }
}

TEST(MbsForces, CoordinateSpringWithoutFreeValueStartsRelaxed) {
  ModelBuilder b("relaxed", 2);
  const PointId o = b.add_point("O", {0, 0, 0}, true);
  const PointId p = b.add_point("P", {0.6, 0.8, 0});
  b.add_bar("bar", o, p, 1.0);
  const CoordId th = b.add_angle("th", VecExpr::fixed({1, 0, 0}), VecExpr::diff(p, o), NAN);
  SpringDamperSpec s;
  s.stiffness = 100.0;  // free_length NaN: the initial angle
  add_coordinate_spring_damper(b, "k", th, s);
  const Model m = b.build();
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(m.nq);
  EvalContext x;
  x.q = m.q0.data();
  x.qd = qd.data();
  double Q = 0.0;  // evaluate() adds to Q
  m.forces[0]->evaluate(x, &Q, nullptr, nullptr);
  EXPECT_NEAR(Q, 0.0, 1e-12);
}

// --- bushing -----------------------------------------------------------------------------
TEST(MbsForces, BushingPlanarKnownValueTangentsAndEnergy) {
  ModelBuilder b("t", 2);
  auto a = b.add_point("A", {0.0, 0.0, 0.0}, true);
  auto p = b.add_point("P", {0.2, 0.1, 0.0});
  b.add_point_mass(p, 1.0);
  BushingSpec s;
  s.stiffness = {1000.0, 3000.0, 0.0};
  s.damping = {10.0, 20.0, 0.0};
  add_bushing(b, "bush", VecExpr::point(a), VecExpr::point(p), s);
  Model m = b.build();
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  st.q[0] += 0.01;
  st.qd[1] = 0.5;
  const Eigen::VectorXd Q = global_q(*m.forces[0], st, m);
  EXPECT_NEAR(Q[0], -10.0, 1e-9);
  EXPECT_NEAR(Q[1], -10.0, 1e-9);  // 20 N s/m * 0.5 m/s
  EXPECT_NEAR(m.forces[0]->potential_energy(st.ctx()), 0.05, 1e-12);
  EXPECT_NEAR(m.forces[0]->dissipated_power(st.ctx()), 5.0, 1e-12);
  for (unsigned seed = 1; seed <= 3; ++seed) {
    expect_tangents(*m.forces[0], random_state(m, seed));
    expect_conservative(*m.forces[0], random_state(m, seed));
  }
}

TEST(MbsForces, BushingSpatialBetweenTwoBodies) {
  ModelBuilder b("t", 3);
  auto o1 = b.add_point("O1", {0, 0, 0});
  auto o2 = b.add_point("O2", {1, 0, 0});
  auto u1 = b.add_vector("u1", {1, 0, 0}), v1 = b.add_vector("v1", {0, 1, 0}),
       w1 = b.add_vector("w1", {0, 0, 1});
  auto u2 = b.add_vector("u2", {1, 0, 0}), v2 = b.add_vector("v2", {0, 1, 0}),
       w2 = b.add_vector("w2", {0, 0, 1});
  const int b1 = b.add_spatial_body("B1", {o1}, {u1, v1, w1}, 1.0, {0, 0, 0}, Mat3::Identity());
  const int b2 = b.add_spatial_body("B2", {o2}, {u2, v2, w2}, 1.0, {1, 0, 0}, Mat3::Identity());
  BushingSpec s;
  s.stiffness = {1e4, 2e4, 3e4};
  s.damping = {10.0, 20.0, 30.0};
  add_bushing(b, "bush", b.body_point(b1, {0.5, 0.1, 0.0}), b.body_point(b2, {0.5, 0.1, 0.0}), s);
  Model m = b.build();
  // Rest: no force at the initial configuration.
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  EXPECT_LE(eval(*m.forces[0], st, false).Q.cwiseAbs().maxCoeff(), 1e-9);
  for (unsigned seed = 1; seed <= 3; ++seed) {
    expect_tangents(*m.forces[0], random_state(m, seed));
    expect_conservative(*m.forces[0], random_state(m, seed));
  }
}

// --- joint friction ----------------------------------------------------------------------
TEST(MbsForces, JointFrictionSaturatesStribeckAndTangent) {
  ModelBuilder b("t", 2);
  auto o = b.add_point("O", {0.0, 0.0, 0.0}, true);
  auto p = b.add_point("P", {0.5, 0.0, 0.0});
  b.add_bar("bar", o, p, 1.0);
  const CoordId th = b.add_angle("theta", VecExpr::fixed({1, 0, 0}), VecExpr::diff(p, o), 0.0);
  FrictionSpec s;
  s.coulomb = 2.0;
  s.static_peak = 1.0;
  s.stribeck_velocity = 0.05;
  s.viscous = 0.1;
  s.smoothing_velocity = 1e-3;
  add_joint_friction(b, "fr", th, s);
  Model m = b.build();
  const Force& f = *m.forces[0];
  ASSERT_EQ(f.cols(), 1);
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  auto force_at = [&](double v) {
    st.qd[th.index] = v;
    return eval(f, st, false).Q[0];
  };
  EXPECT_NEAR(force_at(1.0), -(2.0 + 0.1 * 1.0), 1e-9);   // |v| >> vs, v_smooth: Fc + b v
  EXPECT_NEAR(force_at(-1.0), 2.0 + 0.1 * 1.0, 1e-9);
  EXPECT_NEAR(force_at(0.01), -((2.0 + std::exp(-0.04)) + 0.001), 1e-6);  // Stribeck rise
  EXPECT_EQ(force_at(0.0), 0.0);
  for (double v : {-0.3, -0.02, -5e-4, 2e-4, 0.003, 0.07, 2.0}) {
    st.qd[th.index] = v;
    expect_tangents(f, st);
    EXPECT_GE(f.dissipated_power(st.ctx()), 0.0);
    EXPECT_NEAR(f.dissipated_power(st.ctx()), -eval(f, st, false).Q[0] * v, 1e-12);
    EXPECT_EQ(eval(f, st).K(0, 0), 0.0);
  }
  FrictionSpec bad;
  bad.smoothing_velocity = 0.0;
  EXPECT_THROW(add_joint_friction(b, "bad", th, bad), ModelError);
}

// --- hard stop ---------------------------------------------------------------------------
TEST(MbsForces, HardStopGapContactNoPullAndTangents) {
  ModelBuilder b("t", 2);
  auto p = b.add_point("P", {0.0, 0.0, 0.0});
  b.add_point_mass(p, 1.0);
  const CoordId x = b.point_coord(p, 0);
  HardStopSpec s;
  s.lower = -0.1;
  s.upper = 0.2;
  s.stiffness = 1e5;
  s.damping = 100.0;
  add_hard_stop(b, "stop", x, s);
  Model m = b.build();
  const Force& f = *m.forces[0];
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  auto at = [&](double q, double v) {
    st.q[x.index] = q;
    st.qd[x.index] = v;
    return eval(f, st);
  };
  for (double q : {-0.099, 0.0, 0.15, 0.1999}) {
    const Result r = at(q, 3.0);
    EXPECT_EQ(r.Q[0], 0.0);
    EXPECT_EQ(r.K(0, 0), 0.0);
    EXPECT_EQ(f.potential_energy(st.ctx()), 0.0);
  }
  EXPECT_NEAR(at(-0.11, 0.0).Q[0], 1e3, 1e-9);   // 1 cm in at the lower stop: pushes up
  EXPECT_NEAR(at(0.21, 0.0).Q[0], -1e3, 1e-9);   // and down at the upper one
  EXPECT_NEAR(at(-0.11, -1.0).Q[0], 1e3 + 100.0, 1e-9);  // moving in: damping adds
  EXPECT_NEAR(f.dissipated_power(st.ctx()), 100.0, 1e-9);
  // Leaving fast: the damping would pull; the clamp leaves no force.
  const Result out = at(-0.11, 20.0);
  EXPECT_EQ(out.Q[0], 0.0);
  EXPECT_EQ(out.K(0, 0), 0.0);
  EXPECT_EQ(out.C(0, 0), 0.0);
  EXPECT_GE(f.dissipated_power(st.ctx()), 0.0);
  EXPECT_EQ(at(0.21, -20.0).Q[0], 0.0);
  // Never pulls, anywhere.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uq(-0.3, 0.4), uv(-30.0, 30.0);
  for (int i = 0; i < 200; ++i) {
    const double q = uq(rng);
    const Result r = at(q, uv(rng));
    if (q < s.lower) EXPECT_GE(r.Q[0], 0.0);
    else if (q > s.upper) EXPECT_LE(r.Q[0], 0.0);
    else EXPECT_EQ(r.Q[0], 0.0);
    EXPECT_GE(f.dissipated_power(st.ctx()), 0.0);
  }
  for (auto [q, v] : {std::pair{-0.12, 0.5}, std::pair{-0.105, -2.0}, std::pair{0.23, 1.0},
                      std::pair{0.25, -3.0}}) {
    at(q, v);
    expect_tangents(f, st);
    expect_conservative(f, st);
  }
  EXPECT_THROW(add_hard_stop(b, "bad", x, HardStopSpec{0.2, 0.1, 1.0, 0.0}), ModelError);
}

// --- point load --------------------------------------------------------------------------
TEST(MbsForces, PointLoadFromInputsAndConstantOnAMaterialPoint) {
  ModelBuilder b("t", 2);
  auto i = b.add_point("I", {0.0, 0.0, 0.0});
  auto j = b.add_point("J", {1.0, 0.0, 0.0});
  const int bar = b.add_bar("bar", i, j, 1.0);
  const int fx = b.add_input("fx", "N");
  add_point_load(b, "load", b.body_point(bar, {0.25, 0.0, 0.0}), {fx, -1, -1}, {0.0, -2.0, 5.0});
  Model m = b.build();
  const Force& f = *m.forces[0];
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), Eigen::VectorXd::Constant(1, 8.0)};
  const Eigen::VectorXd Q = global_q(f, st, m);
  // The material point at a quarter of the bar takes 3/4 on I, 1/4 on J (z ignored).
  EXPECT_NEAR(Q[0], 0.75 * 8.0, 1e-12);
  EXPECT_NEAR(Q[1], 0.75 * -2.0, 1e-12);
  EXPECT_NEAR(Q[2], 0.25 * 8.0, 1e-12);
  EXPECT_NEAR(Q[3], 0.25 * -2.0, 1e-12);
  expect_tangents(f, random_state(m, 3));
  // Without inputs only the constant acts.
  st.in.resize(0);
  EXPECT_NEAR(global_q(f, st, m)[0], 0.0, 1e-12);
}

TEST(MbsForces, PointLoadSpatialVirtualPower) {
  ModelBuilder b("t", 3);
  auto o = b.add_point("O", {0, 0, 0});
  auto p = b.add_point("P", {1, 0, 0});
  auto v = b.add_vector("v", {0, 1, 0});
  auto w = b.add_vector("w", {0, 0, 1});
  const int body = b.add_spatial_body("B", {o, p}, {v, w}, 1.0, {0.5, 0, 0}, Mat3::Identity());
  const Vec3 r(0.3, 0.4, 0.5), F(1.0, -2.0, 3.0);
  add_point_load(b, "load", b.body_point(body, r), {-1, -1, -1}, F);
  Model m = b.build();
  // Rigid velocity with angular velocity omega about O: Q . qd = F . (omega x r).
  const Vec3 omega(0.3, -0.7, 1.1);
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), {}};
  const PointInfo& pi = m.points[p.index];
  st.qd.segment<3>(pi.coord) = omega.cross(pi.position);
  for (auto u : {v, w})
    st.qd.segment<3>(m.vectors[u.index].coord) = omega.cross(m.vectors[u.index].direction);
  EXPECT_NEAR(global_q(*m.forces[0], st, m).dot(st.qd), F.dot(omega.cross(r)), 1e-12);
}

// --- body torque -------------------------------------------------------------------------
TEST(MbsForces, BodyTorquePlanarIsACoupleOnABar) {
  ModelBuilder b("t", 2);
  auto i = b.add_point("I", {0.2, 0.1, 0.0});
  auto j = b.add_point("J", {0.8, 0.9, 0.0});
  const int bar = b.add_bar("bar", i, j, 1.0);
  const int tz = b.add_input("tz", "N m");
  add_body_torque(b, "tau", bar, {-1, -1, tz}, {0.0, 0.0, 1.5});
  Model m = b.build();
  const Force& f = *m.forces[0];
  for (unsigned seed = 1; seed <= 5; ++seed) {
    State st = random_state(m, seed);
    st.in = Eigen::VectorXd::Constant(1, 2.5);
    const double tau = 4.0;
    // The exact gradient of tau * atan2(d): the couple +-tau R90 d / |d|^2 on J and I.
    const Eigen::Vector2d d = st.q.segment<2>(2) - st.q.segment<2>(0);
    const Eigen::Vector2d c = tau * Eigen::Vector2d(-d.y(), d.x()) / d.squaredNorm();
    const Eigen::VectorXd Q = global_q(f, st, m);
    EXPECT_LE((Q.segment<2>(2) - c).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((Q.segment<2>(0) + c).cwiseAbs().maxCoeff(), 1e-12);
    expect_tangents(f, st);
  }
}

TEST(MbsForces, BodyTorqueSpatialVirtualPowerAndTangents) {
  ModelBuilder b("t", 3);
  auto o = b.add_point("O", {0.1, 0.2, 0.3});
  auto p = b.add_point("P", {0.1, 0.2, 0.8});
  auto u = b.add_vector("u", {1, 1, 0});
  auto v = b.add_vector("v", {-1, 1, 0});
  const int body = b.add_spatial_body("B", {o, p}, {u, v}, 1.0, {0.1, 0.2, 0.5}, Mat3::Identity());
  const int ty = b.add_input("ty", "N m");
  add_body_torque(b, "tau", body, {-1, ty, -1}, {1.0, 0.0, -2.0});
  Model m = b.build();
  const Force& f = *m.forces[0];
  State st{m.q0, Eigen::VectorXd::Zero(m.nq), Eigen::VectorXd::Constant(1, 0.5)};
  const Vec3 tau(1.0, 0.5, -2.0), omega(0.4, -1.2, 0.9), vel(0.3, 0.1, -0.2);
  // Rigid motion: Q . qd = tau . omega, whatever the translation.
  const PointInfo& po = m.points[o.index];
  const PointInfo& pp = m.points[p.index];
  st.qd.segment<3>(po.coord) = vel;
  st.qd.segment<3>(pp.coord) = vel + omega.cross(pp.position - po.position);
  for (auto e : {u, v})
    st.qd.segment<3>(m.vectors[e.index].coord) = omega.cross(m.vectors[e.index].direction);
  EXPECT_NEAR(global_q(f, st, m).dot(st.qd), tau.dot(omega), 1e-12);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    State r = random_state(m, seed);
    r.in = st.in;
    expect_tangents(f, r);
  }
}

// --- point force plug-in -------------------------------------------------------------------
// A nonlinear force field in r and v, with its exact Jacobians.
class TestField final : public PointForce {
 public:
  explicit TestField(LocalExpr e) : PointForce(std::move(e)) {}
  Vec3 force(double t, const Vec3& r, const Vec3& v, Mat3* dF_dr, Mat3* dF_dv) const override {
    const double s = std::sin(3.0 * r.y() + t);
    const Vec3 F(s * v.x() - 20.0 * r.x(), r.x() * r.y() + v.y() * v.y(), r.z() * v.z() - r.x());
    if (dF_dr) {
      *dF_dr << -20.0, 3.0 * std::cos(3.0 * r.y() + t) * v.x(), 0.0,  //
          r.y(), r.x(), 0.0,                                          //
          -1.0, 0.0, v.z();
    }
    if (dF_dv) *dF_dv << s, 0.0, 0.0, 0.0, 2.0 * v.y(), 0.0, 0.0, 0.0, r.z();
    return F;
  }
};

void add_test_field(ModelBuilder& b, const VecExpr& point) {
  ColumnMap cols;
  auto f = std::make_unique<TestField>(b.compile(point, cols));
  f->set_dofs(cols.dofs());
  f->set_label("field");
  b.add_force(std::move(f));
}

TEST(MbsForces, PointForceTangentsPlanarAndSpatial) {
  {
    ModelBuilder b("t", 2);
    auto i = b.add_point("I", {0.0, 0.0, 0.0});
    auto j = b.add_point("J", {1.0, 0.5, 0.0});
    const int bar = b.add_bar("bar", i, j, 1.0);
    add_test_field(b, b.body_point(bar, {0.4, 0.6, 0.0}));
    Model m = b.build();
    for (unsigned seed = 1; seed <= 3; ++seed) {
      State st = random_state(m, seed);
      st.t = 0.3;
      expect_tangents(*m.forces[0], st);
    }
  }
  {
    ModelBuilder b("t", 3);
    auto o = b.add_point("O", {0.1, 0.2, 0.3});
    auto u = b.add_vector("u", {1, 0, 0}), v = b.add_vector("v", {0, 1, 0}),
         w = b.add_vector("w", {0, 0, 1});
    const int body = b.add_spatial_body("B", {o}, {u, v, w}, 1.0, {0.1, 0.2, 0.3}, Mat3::Identity());
    add_test_field(b, b.body_point(body, {0.5, -0.2, 0.7}));
    Model m = b.build();
    for (unsigned seed = 1; seed <= 3; ++seed) expect_tangents(*m.forces[0], random_state(m, seed));
  }
}

}  // namespace
}  // namespace twin::mbs

namespace twin::mbs {
namespace {

// ---- force elements with their own state ------------------------------------------------

// A first-order lag of a point's x, s' = (x - s) / tau, advanced implicitly over each step
// (s+ = (s + dt/tau x) / (1 + dt/tau)); it pushes the point with -k (x - s), so the state
// matters to the dynamics. Counts its updates.
class LaggedSpring final : public Force {
 public:
  LaggedSpring(double k, double tau) : k_(k), tau_(tau) {}
  int state_size() const override { return 1; }
  void initial_state(const double*, double* s) const override { s[0] = 0.25; }
  void evaluate(const EvalContext& x, double* Q, double* K, double*) const override {
    const double xp = x.q[dofs_[0]];
    double s = x.force_state ? x.force_state[state_offset()] : xp;
    if (x.dt > 0.0) s = (s + x.dt / tau_ * xp) / (1.0 + x.dt / tau_);  // at the end of the step
    Q[0] += -k_ * (xp - s);
    if (K) K[0] += k_ * (x.dt > 0.0 ? 1.0 - (x.dt / tau_) / (1.0 + x.dt / tau_) : 1.0);
  }
  void advance_state(const EvalContext& x, double* s) const override {
    s[0] = (s[0] + x.dt / tau_ * x.q[dofs_[0]]) / (1.0 + x.dt / tau_);
    ++advances;
  }
  mutable int advances = 0;

 private:
  double k_, tau_;
};

TEST(MbsForceState, AdvancedOnceAfterEachConvergedStepAndCarriedByDataCopies) {
  ModelBuilder b("lag", 2);
  auto p = b.add_point("P", {0.0, 0.0, 0.0});
  b.add_point_mass(p, 1.0);
  ColumnMap cols;
  cols.column(b.point_coord(p, 0).index);
  auto f = std::make_unique<LaggedSpring>(100.0, 0.05);
  const LaggedSpring* lag = f.get();
  f->set_dofs(cols.dofs());
  f->set_label("lag");
  b.add_force(std::move(f));
  b.set_initial_velocity(b.point_coord(p, 0), 1.0);
  auto m = std::make_shared<const Model>(b.build());
  ASSERT_EQ(m->force_state_size, 1);
  for (Formulation form : {Formulation::ali3p, Formulation::penalty}) {
    IntegratorOptions o;
    o.formulation = form;
    auto integ = make_integrator(m, o);
    Data d(*m);
    EXPECT_EQ(d.force_state[0], 0.25);  // initial_state
    integ->initialize(d);
    const int before = lag->advances;
    // The reference: the same implicit lag applied to the converged x of every step.
    double s_ref = d.force_state[0];
    for (int i = 0; i < 200; ++i) {
      ASSERT_TRUE(integ->step(d, 1e-3).converged);
      s_ref = (s_ref + 1e-3 / 0.05 * d.q[0]) / (1.0 + 1e-3 / 0.05);
      ASSERT_NEAR(d.force_state[0], s_ref, 1e-15) << i;
    }
    EXPECT_EQ(lag->advances - before, 200);  // once per step, not per iteration
    // A copy steps to the same state; changing the copy's state changes its dynamics only.
    Data c = d;
    ASSERT_TRUE(integ->step(d, 1e-3).converged);
    ASSERT_TRUE(integ->step(c, 1e-3).converged);
    EXPECT_EQ(c.force_state[0], d.force_state[0]);
    EXPECT_EQ(c.q[0], d.q[0]);
    c.force_state[0] += 0.1;
    ASSERT_TRUE(integ->step(c, 1e-3).converged);
    ASSERT_TRUE(integ->step(d, 1e-3).converged);
    EXPECT_GT(std::abs(c.q[0] - d.q[0]), 1e-9);
  }
}

}  // namespace
}  // namespace twin::mbs
