// TMeasy: the VW-van reference values, load interpolation, the characteristic and its
// derivative, partials against central differences, symmetry, the friction ellipse,
// deflection dynamics, stand-still on a slope, and the YAML parameter files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "twin/tire/tmeasy.hpp"

namespace twin::tire {
namespace {

// The public VW-van longitudinal set (Rill); lateral, trail and deflection values are
// plausible assumptions for the tests (they do not enter the longitudinal references).
TmeasyModel vw_van() {
  TmeasyModel m;
  m.name = "vw_van (test)";
  m.fz_nominal = 1900.0;
  m.unloaded_radius = 0.30;
  m.vertical_stiffness = 180e3;
  m.longitudinal.df0 = {34910.7021, 73974.3082};
  m.longitudinal.f_max = {2145.5102, 4140.6407};
  m.longitudinal.f_slide = {1522.8229, 2922.8487};
  m.longitudinal.s_max = {0.13913, 0.13913};
  m.longitudinal.s_slide = {0.66667, 0.66667};
  m.lateral.df0 = {30000.0, 52000.0};
  m.lateral.f_max = {1900.0, 3600.0};
  m.lateral.f_slide = {1800.0, 3400.0};
  m.lateral.s_max = {0.20, 0.22};
  m.lateral.s_slide = {0.80, 1.00};
  m.trail_n0 = {0.178, 0.190};
  m.trail_sy0 = {0.20, 0.20};
  m.trail_sye = {0.50, 0.50};
  m.rolling_resistance = {0.010, 0.011};
  m.cx = 160e3;
  m.dx = 500.0;
  m.cy = 130e3;
  m.dy = 400.0;
  return m;
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

TireInput at_slip(double fz, double kappa, double alpha) {
  TireInput in;
  in.fz = fz;
  in.slip_given = true;
  in.kappa = kappa;
  in.alpha = alpha;
  in.omega = 30.0;
  return in;
}

TEST(TireTmeasy, LoadInterpolationReproducesBothLoadsAndTheVwReferenceAtOneAndAHalf) {
  const TmeasyModel m = vw_van();
  const double fzn = m.fz_nominal;
  const TmeasyCurveAtLoad a = curve_at_load(m.longitudinal, fzn, fzn);
  const TmeasyCurveAtLoad b = curve_at_load(m.longitudinal, 2.0 * fzn, fzn);
  EXPECT_LT(rel(a.f_max, 2145.5102), 1e-13);
  EXPECT_LT(rel(b.f_max, 4140.6407), 1e-13);
  EXPECT_LT(rel(a.df0, 34910.7021), 1e-13);
  EXPECT_LT(rel(b.df0, 73974.3082), 1e-13);
  const TmeasyCurveAtLoad c = curve_at_load(m.longitudinal, 1.5 * fzn, fzn);
  // Exact decimal values of the quadratic at 1.5 FzN (hand arithmetic) ...
  EXPECT_LT(rel(c.f_max, 3161.8729125), 1e-12);
  EXPECT_LT(rel(c.df0, 53923.39215), 1e-12);
  // ... and the published values, which are rounded (to 1e-4 N and 1e-3 N).
  EXPECT_LT(rel(c.f_max, 3161.8729), 5e-9);
  EXPECT_LT(rel(c.df0, 53923.392), 5e-9);
  std::printf("[tmeasy] 1.5 FzN: FxM %.7f (rel err vs 3161.8729: %.2e), dFx0 %.5f (vs 53923.392: %.2e)\n",
              c.f_max, rel(c.f_max, 3161.8729), c.df0, rel(c.df0, 53923.392));
  // Linear for sM, sS.
  EXPECT_DOUBLE_EQ(c.s_max, 0.13913);
  EXPECT_NEAR(load_linear({1.0, 3.0}, 1.5 * fzn, fzn), 2.0, 1e-15);
}

TEST(TireTmeasy, VwVanPureLongitudinalReferenceValuesAtNominalLoad) {
  const TmeasyModel m = vw_van();
  const double fz = m.fz_nominal;
  const TireOutput peak = tmeasy_steady(m, at_slip(fz, 0.13913, 0.0));
  const TireOutput slide = tmeasy_steady(m, at_slip(fz, 0.66667, 0.0));
  const TireOutput beyond = tmeasy_steady(m, at_slip(fz, 1.5, 0.0));
  const TireOutput zero = tmeasy_steady(m, at_slip(fz, 0.0, 0.0));
  EXPECT_LT(rel(peak.fx, 2145.5102), 1e-9);
  EXPECT_LT(rel(slide.fx, 1522.8229), 1e-9);
  EXPECT_LT(rel(beyond.fx, 1522.8229), 1e-9);
  EXPECT_LT(rel(zero.d_dkappa.fx, 34910.7021), 1e-9);
  EXPECT_EQ(zero.fx, 0.0);
  std::printf("[tmeasy] FzN: Fx(sM) rel err %.2e, Fx(sS) %.2e, Fx(1.5) %.2e, dFx/ds(0) %.2e\n",
              rel(peak.fx, 2145.5102), rel(slide.fx, 1522.8229), rel(beyond.fx, 1522.8229),
              rel(zero.d_dkappa.fx, 34910.7021));
  // The slope just off zero (through the generalized slip) is the same.
  const TireOutput small = tmeasy_steady(m, at_slip(fz, 1e-7, 0.0));
  EXPECT_LT(rel(small.d_dkappa.fx, 34910.7021), 1e-6);
  // The peak is a maximum: zero slope there.
  EXPECT_NEAR(peak.d_dkappa.fx, 0.0, 1e-6 * 34910.7021);
}

TEST(TireTmeasy, CharacteristicDerivativeMatchesCentralDifferencesInEverySegment) {
  const TmeasyModel m = vw_van();
  const TmeasyCurveAtLoad c = curve_at_load(m.longitudinal, 1.3 * m.fz_nominal, m.fz_nominal);
  for (double s : {1e-4, 0.02, 0.08, 0.13, 0.2, 0.4, 0.6, 0.9, 2.0}) {
    const double h = 1e-6;
    const double fd = (characteristic(c, s + h).f - characteristic(c, s - h).f) / (2 * h);
    const CurveValue v = characteristic(c, s);
    EXPECT_NEAR(v.df_ds, fd, 1e-6 * c.df0) << "s = " << s;
    EXPECT_NEAR(v.f_over_s * s, v.f, 1e-9 * c.f_max);
  }
  // Continuous at sM and sS.
  EXPECT_NEAR(characteristic(c, c.s_max * (1 - 1e-12)).f, characteristic(c, c.s_max * (1 + 1e-12)).f, 1e-6);
  EXPECT_NEAR(characteristic(c, c.s_slide * (1 - 1e-12)).f, characteristic(c, c.s_slide * (1 + 1e-12)).f, 1e-6);
  EXPECT_DOUBLE_EQ(characteristic(c, 0.0).f_over_s, c.df0);
}

TEST(TireTmeasy, ForcesAreOddInSlipAndTheTrailIsEven) {
  const TmeasyModel m = vw_van();
  for (double k : {0.01, 0.1, 0.3, 0.9}) {
    for (double a : {0.0, 0.02, 0.1, 0.4}) {
      const TireOutput p = tmeasy_steady(m, at_slip(2500.0, k, a));
      const TireOutput q = tmeasy_steady(m, at_slip(2500.0, -k, a));
      const TireOutput r = tmeasy_steady(m, at_slip(2500.0, k, -a));
      EXPECT_NEAR(q.fx, -p.fx, 1e-9 * std::abs(p.fx) + 1e-12);
      EXPECT_NEAR(q.fy, p.fy, 1e-9 * std::abs(p.fy) + 1e-12);
      EXPECT_NEAR(r.fy, -p.fy, 1e-9 * std::abs(p.fy) + 1e-12);
      EXPECT_NEAR(r.fx, p.fx, 1e-9 * std::abs(p.fx) + 1e-12);
      EXPECT_NEAR(r.mz, -p.mz, 1e-9 * std::abs(p.mz) + 1e-12);
    }
  }
  // TYDEX signs: Fy opposes alpha, Mz aligns (same sign as alpha) at small slip.
  const TireOutput o = tmeasy_steady(m, at_slip(1900.0, 0.0, 0.03));
  EXPECT_LT(o.fy, 0.0);
  EXPECT_GT(o.mz, 0.0);
}

TEST(TireTmeasy, CombinedForceIsBoundedByTheCombinedPeakAndReducesEachComponent) {
  const TmeasyModel m = vw_van();
  const double fz = 2200.0;
  const TmeasyCurveAtLoad cx = curve_at_load(m.longitudinal, fz, m.fz_nominal);
  const TmeasyCurveAtLoad cy = curve_at_load(m.lateral, fz, m.fz_nominal);
  // TMeasy's normalisation ([R1] 3.6): the force points along the normalised slip
  // (sx / sxn, sy / syn) and its magnitude is at most FM(phi) = |(FxM cos, FyM sin)|.
  const double ax = cx.f_max / cx.df0, ay = cy.f_max / cy.df0;
  const double sxn = cx.s_max / (cx.s_max + cy.s_max) + ax / (ax + ay);
  const double syn = cy.s_max / (cx.s_max + cy.s_max) + ay / (ax + ay);
  double worst = 0.0;
  for (double k = -1.0; k <= 1.0; k += 0.05) {
    for (double a = -0.8; a <= 0.8; a += 0.04) {
      const TireOutput c = tmeasy_steady(m, at_slip(fz, k, a));
      const double xn = k / sxn, yn = -std::tan(a) / syn, s = std::hypot(xn, yn);
      if (s == 0.0) continue;
      const double fm = std::hypot(cx.f_max * xn / s, cy.f_max * yn / s);
      const double f = std::hypot(c.fx, c.fy);
      worst = std::max(worst, f / fm);
      // Direction: along the normalised slip.
      EXPECT_NEAR(c.fx * yn - c.fy * xn, 0.0, 1e-9 * f * s + 1e-20);
      const TireOutput px = tmeasy_steady(m, at_slip(fz, k, 0.0));
      const TireOutput py = tmeasy_steady(m, at_slip(fz, 0.0, a));
      EXPECT_LE(std::abs(c.fx), std::abs(px.fx) + 1e-9);
      EXPECT_LE(std::abs(c.fy), std::abs(py.fy) + 1e-9);
    }
  }
  EXPECT_LE(worst, 1.0 + 1e-12);
  EXPECT_GT(worst, 0.99);  // the peak is reached
}

// Partials from the dual numbers against central differences of the values.
void expect_partials(const TmeasyModel& m, const TireInput& in) {
  const TireOutput o = tmeasy_steady(m, in);
  auto fd = [&](auto set) {
    TireInput p = in, q = in;
    const double h = 1e-7 * std::max(1.0, std::abs(set(p, 0.0)));
    set(p, h);
    set(q, -h);
    const TireOutput a = tmeasy_steady(m, p), b = tmeasy_steady(m, q);
    return TirePartials{(a.fx - b.fx) / (2 * h), (a.fy - b.fy) / (2 * h), (a.mz - b.mz) / (2 * h)};
  };
  auto near = [&](const TirePartials& x, const TirePartials& y, const char* what) {
    const double sc = 1e-5 * (std::abs(y.fx) + std::abs(y.fy) + 1.0);
    EXPECT_NEAR(x.fx, y.fx, sc) << what;
    EXPECT_NEAR(x.fy, y.fy, sc) << what;
    EXPECT_NEAR(x.mz, y.mz, 1e-5 * (std::abs(y.mz) + 1.0)) << what;
  };
  if (in.slip_given) {
    near(o.d_dkappa, fd([](TireInput& t, double h) { return t.kappa += h; }), "kappa");
    near(o.d_dalpha, fd([](TireInput& t, double h) { return t.alpha += h; }), "alpha");
  } else {
    near(o.d_dvx, fd([](TireInput& t, double h) { return t.vx += h; }), "vx");
    near(o.d_dvy, fd([](TireInput& t, double h) { return t.vy += h; }), "vy");
    near(o.d_domega, fd([](TireInput& t, double h) { return t.omega += h; }), "omega");
  }
}

TEST(TireTmeasy, PartialsMatchCentralDifferences) {
  const TmeasyModel m = vw_van();
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> v(2.0, 30.0), slip(-0.5, 0.5), fz(500.0, 4000.0);
  for (int i = 0; i < 200; ++i) {
    TireInput in;
    in.fz = fz(rng);
    in.vx = v(rng);
    in.vy = slip(rng) * in.vx * 0.5;
    in.omega = in.vx * (1.0 + slip(rng)) / 0.295;
    SCOPED_TRACE(i);
    expect_partials(m, in);
    expect_partials(m, at_slip(in.fz, slip(rng), slip(rng)));
  }
}

TEST(TireTmeasy, DeflectionDynamicsSettleOnTheSteadyStateForceAndTheStepTangentIsExact) {
  const TmeasyModel m = vw_van();
  TireInput in;
  in.fz = 1900.0;
  in.vx = 15.0;
  in.vy = -0.4;
  in.omega = 15.0 * 1.05 / 0.2965;
  const TireOutput steady = tmeasy_steady(m, in);
  TmeasyState s;
  TireOutput o;
  for (int i = 0; i < 2000; ++i) o = tmeasy_step(m, in, s, 1e-3);
  EXPECT_NEAR(o.fx, steady.fx, 1e-6 * std::abs(steady.fx));
  EXPECT_NEAR(o.fy, steady.fy, 1e-6 * std::abs(steady.fy));
  EXPECT_NEAR(s.xe, steady.fx / m.cx, 1e-9);
  // The rate form agrees: zero rate at the settled state.
  const TmeasyRates r = tmeasy_dynamic(m, in, s);
  EXPECT_NEAR(r.rate.xe, 0.0, 1e-9);
  EXPECT_NEAR(r.out.fx, steady.fx, 1e-6 * std::abs(steady.fx));
  // Partials of one step from a fresh state against central differences.
  const TmeasyState s0{0.002, -0.001};
  TmeasyState a = s0;
  const TireOutput base = tmeasy_step(m, in, a, 1e-3);
  const double h = 1e-6;
  TireInput p = in, q = in;
  p.vx += h;
  q.vx -= h;
  TmeasyState sp = s0, sq = s0;
  const double dfx = (tmeasy_step(m, p, sp, 1e-3).fx - tmeasy_step(m, q, sq, 1e-3).fx) / (2 * h);
  EXPECT_NEAR(base.d_dvx.fx, dfx, 1e-5 * std::abs(dfx) + 1e-6);
  p = in;
  q = in;
  p.omega += h;
  q.omega -= h;
  sp = s0;
  sq = s0;
  const double dfo = (tmeasy_step(m, p, sp, 1e-3).fx - tmeasy_step(m, q, sq, 1e-3).fx) / (2 * h);
  EXPECT_NEAR(base.d_domega.fx, dfo, 1e-5 * std::abs(dfo) + 1e-6);
}

// A point mass on a 10 % slope, wheel locked (omega = 0), the tire force from the
// deflection model, semi-implicit Euler at 1 ms. Returns the creep from t = 5 s (the
// start-up oscillation on the tread spring has decayed) to 15 s.
double creep_on_slope(const TmeasyModel& m, double* settle = nullptr, bool* stuck = nullptr) {
  const double g = 9.81, theta = std::atan(0.10);
  const double mass = m.fz_nominal / (g * std::cos(theta));
  const double downhill = mass * g * std::sin(theta);  // N, along -x
  double x = 0.0, v = 0.0, x2 = 0.0;
  TmeasyState s;
  const double dt = 1e-3;
  bool stick = false;
  for (int i = 1; i <= 15000; ++i) {
    TireInput in;
    in.fz = m.fz_nominal;
    in.vx = v;
    in.omega = 0.0;
    const TireOutput o = tmeasy_step(m, in, s, dt, &stick);
    v += dt * (o.fx - downhill) / mass;
    x += dt * v;
    if (i == 5000) x2 = x;
  }
  if (settle) *settle = x2;
  if (stuck) *stuck = stick;
  return x - x2;
}

TEST(TireTmeasy, ParkedOnATenPercentSlopeWithTheWheelLockedCreepsLessThanAMillimetreIn10s) {
  const TmeasyModel m = vw_van();
  double settle = 0.0;
  bool stuck = false;
  const double creep = creep_on_slope(m, &settle, &stuck);
  std::printf("[tmeasy] slope 10%%, locked: settles at %.4f mm, creep 5..15 s %.3e mm\n",
              1e3 * settle, 1e3 * creep);
  EXPECT_LT(std::abs(creep), 1e-3);
  EXPECT_TRUE(stuck);
  // The static deflection W / cx.
  EXPECT_NEAR(settle, -1900.0 * 0.10 / m.cx, 0.2e-3);
  // Without the stick state the slip-force model creeps at W vN s_hat_xN / dF0.
  TmeasyModel no_stick = m;
  no_stick.v_standstill = 0.0;
  const double creep2 = creep_on_slope(no_stick);
  std::printf("[tmeasy] without the stick state: creep 5..15 s %.3f mm\n", 1e3 * creep2);
  EXPECT_GT(std::abs(creep2), 10.0 * std::abs(creep));
}

TEST(TireTmeasy, LockedWheelSlidingFastIsNotStuck) {
  const TmeasyModel m = vw_van();
  TireInput in;
  in.fz = 1900.0;
  in.vx = 0.08;  // below v_standstill, but the spring force would exceed the peak
  TmeasyState s{0.02, 0.0};  // 20 mm: 3200 N > FxM
  bool stick = true;
  const TireOutput o = tmeasy_step(m, in, s, 1e-3, &stick);
  EXPECT_FALSE(stick);
  EXPECT_LT(std::abs(o.fx), 1.01 * 3200.0);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(TireTmeasyFile, TheExampleFileLoadsAndValidates) {
  const std::string path = std::string(TWIN_SOURCE_DIR) + "/twin/models/tires/tmeasy_155_80R13.yaml";
  const TmeasyModel m = load_tmeasy(path);
  EXPECT_EQ(m.name, path);
  EXPECT_GT(m.fz_nominal, 0.0);
  EXPECT_NO_THROW(validate(m));
  const TireOutput o = tmeasy_steady(m, at_slip(m.fz_nominal, m.longitudinal.s_max[0], 0.0));
  EXPECT_LT(rel(o.fx, m.longitudinal.f_max[0]), 1e-9);
}

void expect_error(const std::string& text, int line, const std::string& needle) {
  try {
    parse_tmeasy(text, "bad.yaml");
    ADD_FAILURE() << "no error for " << needle;
  } catch (const TireFileError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("bad.yaml:" + std::to_string(line) + ": ", 0), 0u) << e.what();
  }
}

TEST(TireTmeasyFile, ErrorsNameTheFileLineAndKey) {
  const std::string good = slurp(std::string(TWIN_SOURCE_DIR) + "/twin/models/tires/tmeasy_155_80R13.yaml");
  ASSERT_NO_THROW(parse_tmeasy(good, "good.yaml"));
  // Replace one line of the example, find its number.
  auto with = [&](const std::string& from, const std::string& to, int* line) {
    const std::size_t at = good.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    *line = 1 + static_cast<int>(std::count(good.begin(), good.begin() + at, '\n'));
    std::string t = good;
    t.replace(at, from.size(), to);
    return t;
  };
  int line = 0;
  std::string t = with("fz_nominal: 3000", "fz_nominal: abc", &line);
  expect_error(t, line, "tmeasy.fz_nominal: 'abc' is not a number");
  t = with("fz_nominal: 3000", "fz_nominl: 3000", &line);
  expect_error(t, line, "tmeasy.fz_nominl: unknown key");
  t = with("s_max: [0.12, 0.11]", "s_max: [0.12]", &line);
  expect_error(t, line, "tmeasy.longitudinal.s_max: expected [value at FzN, value at 2 FzN]");
  t = with("s_slide: [0.50, 0.80]", "s_slide: [0.10, 0.80]", &line);
  expect_error(t, line, "s_slide: must be > s_max");
}

}  // namespace
}  // namespace twin::tire
