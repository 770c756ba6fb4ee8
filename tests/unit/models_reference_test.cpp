// The reference problems of the multibody engine, run from the shipped example files:
// IFToMM A01 (pendulum), A02 (N-four-bar, N = 40), A03 (Andrews' squeezer), the
// five-bar and four-bar linkages. Figures are recorded as test properties
// (--gtest_output=xml) and quoted in docs/performance.md.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "twin/mbs/integrator.hpp"
#include "twin/models/model_file.hpp"

namespace twin::mbs {
namespace {

std::shared_ptr<const Model> load(const std::string& name) {
  return std::make_shared<const Model>(
      twin::models::load_model(std::string(TWIN_SOURCE_DIR) + "/examples/models/" + name));
}

struct SimRun {
  Data d;
  double energy_drift = 0.0;     // max |E - E0|
  double max_violation = 0.0;    // max |Phi| over the run
  double mean_iterations = 0.0;
};

SimRun simulate(const std::shared_ptr<const Model>& m, Formulation f, double dt, double t_end) {
  IntegratorOptions o = options_from(m->solver);
  o.formulation = f;
  auto integ = make_integrator(m, o);
  SimRun r{Data(*m)};
  integ->initialize(r.d);
  const double e0 = kinetic_energy(*m, r.d) + potential_energy(*m, r.d);
  const long n = std::lround(t_end / dt);
  long iters = 0;
  for (long i = 0; i < n; ++i) {
    const StepReport s = integ->step(r.d, dt);
    if (!s.converged) {
      ADD_FAILURE() << s.message;
      break;
    }
    iters += s.iterations;
    r.energy_drift = std::max(r.energy_drift, std::abs(kinetic_energy(*m, r.d) + potential_energy(*m, r.d) - e0));
    r.max_violation = std::max(r.max_violation, constraint_violation(*m, r.d).position);
  }
  r.mean_iterations = double(iters) / double(n);
  return r;
}

std::string sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3e", v);
  return b;
}

double coord(const Model& m, const Data& d, const std::string& name) {
  const int i = m.coordinate_index(name);
  EXPECT_GE(i, 0) << name;
  return i >= 0 ? d.q[i] : NAN;
}

// ---- A01 -------------------------------------------------------------------------------
TEST(ReferenceA01, PendulumAt10sWithin1e4AndEnergyDrift) {
  auto m = load("pendulum.yaml");
  const SimRun r1 = simulate(m, Formulation::ali3p, 1e-3, 1.0);
  EXPECT_NEAR(coord(*m, r1.d, "P.x"), -0.986291751, 1e-4);
  EXPECT_NEAR(coord(*m, r1.d, "P.y"), -0.165010853, 1e-4);
  const SimRun r = simulate(m, Formulation::ali3p, 1e-3, 10.0);
  const double err = std::hypot(coord(*m, r.d, "P.x") - 0.275087463, coord(*m, r.d, "P.y") + 0.961419205);
  EXPECT_LT(err, 1e-4);
  RecordProperty("error_10s_m", sci(err));
  RecordProperty("energy_drift_10s_J", sci(r.energy_drift));
  // Long run: the trapezoidal rule with projections neither gains nor loses energy
  // systematically; 100 s = 42 periods.
  const SimRun lr = simulate(m, Formulation::ali3p, 1e-3, 100.0);
  RecordProperty("energy_drift_100s_J", sci(lr.energy_drift));
  EXPECT_LT(lr.energy_drift, 1e-2);  // of |E| = 9.81 J
  EXPECT_LT(lr.max_violation, 1e-10);
}

// ---- A02 -------------------------------------------------------------------------------
// B0 after t_end: the mechanism crosses its first singular (horizontal) position at 0.72 s.
Vec3 b0(const SimRun& r, const Model& m) { return {coord(m, r.d, "B0.x"), coord(m, r.d, "B0.y"), 0.0}; }

TEST(ReferenceA02, NFourBarCrossesSingularPositionsFor20s) {
  auto m = load("n_four_bar_40.yaml");
  ASSERT_EQ(m->nq, 83);
  const SimRun r = simulate(m, Formulation::ali3p, 1e-3, 20.0);
  // Exact parallelogram motion is a compound pendulum (one turn per 1.9656 s; 20 singular
  // crossings in 20 s): at 20 s B0 = (0.41090, 0.91168) (derived, not the benchmark's file).
  const Vec3 p = b0(r, *m);
  const double err = std::hypot(p.x() - 0.41090, p.y() - 0.91168);
  RecordProperty("b0_error_20s_m", sci(err));
  RecordProperty("max_violation", sci(r.max_violation));
  RecordProperty("mean_iterations", sci(r.mean_iterations));
  EXPECT_LT(err, 1e-3);                 // the benchmark's high-accuracy bound
  EXPECT_LT(r.max_violation, 1e-9);     // at solver tolerance through every crossing
  EXPECT_LT(r.energy_drift, 0.1);       // of about 200 J of kinetic energy swings
}

TEST(ReferenceA02, SecondOrderConvergenceAcrossTheFirstSingularity) {
  auto m = load("n_four_bar_40.yaml");
  const double dt = 4e-3, t_end = 1.0;  // past the crossing at 0.72 s
  const Vec3 ref = b0(simulate(m, Formulation::ali3p, dt / 16, t_end), *m);
  const double e1 = (b0(simulate(m, Formulation::ali3p, dt, t_end), *m) - ref).norm();
  const double e2 = (b0(simulate(m, Formulation::ali3p, dt / 2, t_end), *m) - ref).norm();
  const double e4 = (b0(simulate(m, Formulation::ali3p, dt / 4, t_end), *m) - ref).norm();
  RecordProperty("errors", sci(e1) + " " + sci(e2) + " " + sci(e4));
  EXPECT_GT(e1 / e2, 3.0);
  EXPECT_LT(e1 / e2, 5.5);
  EXPECT_GT(e2 / e4, 3.0);
  EXPECT_LT(e2 / e4, 5.5);
}

// ---- A03 -------------------------------------------------------------------------------
const char* kAndrewsAngles[] = {"beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"};
const double kAndrewsRef[] = {15.81077119629904, -15.75637105984298, 0.04082224013073101, -0.5347301163226948,
                              0.5244099658805304, 0.5347301163226948, 1.048080741042263};

double andrews_error(const Model& m, const Data& d) {
  double e = 0.0;
  for (int k = 0; k < 7; ++k) e = std::max(e, std::abs(coord(m, d, kAndrewsAngles[k]) - kAndrewsRef[k]));
  return e;
}

TEST(ReferenceA03, AndrewsAnglesAt30msWithin1e3AtSecondOrder) {
  auto m = load("andrews.yaml");
  const double e20 = andrews_error(*m, simulate(m, Formulation::ali3p, 2e-5, 0.03).d);
  const double e10 = andrews_error(*m, simulate(m, Formulation::ali3p, 1e-5, 0.03).d);
  const double e5 = andrews_error(*m, simulate(m, Formulation::ali3p, 5e-6, 0.03).d);
  RecordProperty("errors_20_10_5us", sci(e20) + " " + sci(e10) + " " + sci(e5));
  EXPECT_LT(e10, 1e-3);  // at dt = 10 us
  EXPECT_GT(e20 / e10, 3.0);
  EXPECT_LT(e20 / e10, 5.0);
  EXPECT_GT(e10 / e5, 3.0);
  EXPECT_LT(e10 / e5, 5.0);
  const double er = andrews_error(*m, simulate(m, Formulation::matrix_r, 1e-5, 0.03).d);
  RecordProperty("matrixr_error_10us", sci(er));
  EXPECT_LT(er, 1e-3);
}

// ---- five-bar and four-bar -------------------------------------------------------------------
double max_diff(const Data& a, const Data& b, int nq) {
  return (a.q.head(nq) - b.q.head(nq)).lpNorm<Eigen::Infinity>();
}

// The three formulations integrate different equations (the trapezoidal rule on q with
// projections, on z, and on q with constraint springs); at dt = 20 us they agree after 1 s
// to 1e-6 in every coordinate. At 0.1 ms the penalty formulation is still 2.4e-6 away.
TEST(ReferenceFiveBar, FormulationsAgreeAtSmallSteps) {
  auto m = load("five_bar.yaml");
  const SimRun a = simulate(m, Formulation::ali3p, 2e-5, 1.0);
  const SimRun r = simulate(m, Formulation::matrix_r, 2e-5, 1.0);
  const SimRun p = simulate(m, Formulation::penalty, 2e-5, 1.0);
  const double ar = max_diff(a.d, r.d, m->nq), ap = max_diff(a.d, p.d, m->nq), rp = max_diff(r.d, p.d, m->nq);
  RecordProperty("ali3p_vs_matrixr", sci(ar));
  RecordProperty("ali3p_vs_penalty", sci(ap));
  RecordProperty("matrixr_vs_penalty", sci(rp));
  EXPECT_LT(ar, 1e-6);
  EXPECT_LT(ap, 1e-6);
  EXPECT_LT(rp, 1e-6);
  // The penalty formulation keeps a violation of order force / alpha.
  EXPECT_LT(p.max_violation, 1e-7);
}

// matrix-R carries the last step's accelerations and contraction into the next step's
// predictor and first stopping test (FormulationBase::history_weight), so the first
// update may end a step. A state changed between steps (an observer's correction) must
// drop that history: run twice side by side, the second time nudging a velocity by
// 1e-12 rad/s before every step; the nudged run never ends a step at its first update.
// The two runs stay within the 1e-6 the formulations agree to (both stop within the
// Newton tolerance, at different iterations; the five-bar amplifies the difference).
TEST(ReferenceFiveBar, MatrixRDropsItsHistoryWhenTheStateIsChanged) {
  auto m = load("five_bar.yaml");
  IntegratorOptions o = options_from(m->solver);
  o.formulation = Formulation::matrix_r;
  auto plain = make_integrator(m, o), nudged = make_integrator(m, o);
  Data a(*m), b(*m);
  plain->initialize(a);
  nudged->initialize(b);
  const int th = m->coordinate_index("theta1");
  ASSERT_GE(th, 0);
  const double dt = 2e-3;
  int single_a = 0, single_b = 0;
  for (int i = 0; i < 200; ++i) {
    const StepReport ra = plain->step(a, dt);
    b.qd[th] += 1e-12;
    const StepReport rb = nudged->step(b, dt);
    ASSERT_TRUE(ra.converged && rb.converged) << ra.message << rb.message;
    single_a += ra.iterations == 1;
    single_b += rb.iterations == 1;
  }
  RecordProperty("steps_ending_at_the_first_update_of_200", single_a);
  EXPECT_GT(single_a, 10);  // the history works at all
  EXPECT_EQ(single_b, 0);   // and is dropped when the state was changed
  EXPECT_LT(max_diff(a, b, m->nq), 1e-6);
}

TEST(ReferenceFourBar, AssemblesAndRunsWithEveryFormulation) {
  auto m = load("four_bar.yaml");
  for (Formulation f : {Formulation::ali3p, Formulation::matrix_r, Formulation::penalty}) {
    SCOPED_TRACE(to_string(f));
    const SimRun r = simulate(m, f, 1e-3, 1.0);
    EXPECT_NEAR(r.d.t, 1.0, 1e-9);
    EXPECT_LT(r.max_violation, 1e-5);
    EXPECT_LT(r.energy_drift, 1e-2 * 100.0);
  }
}

}  // namespace
}  // namespace twin::mbs

// ---- bad input that only the kinematics can see -----------------------------------------------
namespace twin::mbs {
namespace {

std::string initialize_error(const std::string& yaml) {
  auto m = std::make_shared<const Model>(twin::models::parse_model(yaml, "bad.yaml"));
  auto integ = make_integrator(m, IntegratorOptions{});
  Data d(*m);
  try {
    integ->initialize(d);
  } catch (const KinematicsError& e) {
    return e.what();
  }
  return "";
}

const char* kHead = R"(format: twin-model/1
name: bad
dimension: 2
gravity: [0, -9.81]
points:
  O: {fixed: [0, 0]}
  P: [1, 0]
  Z: [5, 5]
bodies:
  a: {type: bar, points: [O, P], mass: 1}
)";

TEST(ModelKinematicErrors, ALoopThatCannotCloseNamesTheConstraintAndLine) {
  // O-P-Q closed by a 1 m, a 5 m and a 3 m bar: no triangle.
  std::string yaml = kHead;
  yaml.insert(yaml.find("  Z: [5, 5]"), "  Q: [3, 0]\n");
  const std::string e = initialize_error(yaml + "  b: {type: bar, points: [P, Q], mass: 1, length: 5}\n"
                                                "  c: {type: bar, points: [O, Q], mass: 1}\n"
                                                "  zm: {type: point_mass, point: Z, mass: 1}\n");
  EXPECT_NE(e.find("do not assemble"), std::string::npos) << e;
  EXPECT_NE(e.find("bad.yaml:1"), std::string::npos) << e;  // the line of the worst bar
  EXPECT_NE(e.find("bar '"), std::string::npos) << e;
}

TEST(ModelKinematicErrors, AMasslessFreePointNamesTheCoordinateAndLine) {
  const std::string e = initialize_error(kHead);  // Z has neither mass nor constraint
  EXPECT_NE(e.find("bad.yaml:8"), std::string::npos) << e;
  EXPECT_NE(e.find("'Z.x'"), std::string::npos) << e;
  EXPECT_NE(e.find("singular"), std::string::npos) << e;
}

}  // namespace
}  // namespace twin::mbs
