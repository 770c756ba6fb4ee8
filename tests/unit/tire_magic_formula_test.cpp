// Magic Formula against the real PAC2002 files: slopes at zero slip equal the stiffness
// formulas, large-slip limits, odd symmetry when the coefficients are symmetric, combined
// slip (friction circle), partials against central differences, My in both forms.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "twin/tire/magic_formula.hpp"

namespace twin::tire {
namespace {

std::string data(const std::string& f) { return std::string(TWIN_SOURCE_DIR) + "/tests/data/tir/" + f; }

class TireMagicFormula : public ::testing::TestWithParam<const char*> {
 protected:
  MagicFormula m_ = load_magic_formula(data(GetParam()));
};

TireInput slip(double fz, double kappa, double alpha, double gamma = 0.0) {
  TireInput in;
  in.fz = fz;
  in.slip_given = true;
  in.kappa = kappa;
  in.alpha = alpha;
  in.gamma = gamma;
  in.vx = 10.0;
  return in;
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// Kx and Ky straight from the coefficients, (4.E15) and the PAC2002 (4.E25).
double kx_formula(const MagicFormula& m, double fz) {
  const double fz0 = m[FNOMIN] * m[LFZO], dfz = (fz - fz0) / fz0;
  return fz * (m[PKX1] + m[PKX2] * dfz) * std::exp(m[PKX3] * dfz) * m[LKX];
}
double ky_formula(const MagicFormula& m, double fz) {
  const double fz0 = m[FNOMIN] * m[LFZO];
  return m[PKY1] * fz0 * std::sin(2.0 * std::atan(fz / (m[PKY2] * fz0))) * m[LKY];
}

TEST_P(TireMagicFormula, SlopeAtZeroSlipIsTheStiffnessBCD) {
  double worst_x = 0.0, worst_y = 0.0;
  for (double f : {0.3, 0.7, 1.0, 1.6}) {
    const double fz = f * m_[FNOMIN];
    const MfPureTerms t = mf_pure_terms(m_, fz, 0.0);
    EXPECT_LT(rel(t.kx, kx_formula(m_, fz)), 1e-14);
    EXPECT_LT(rel(t.ky, ky_formula(m_, fz)), 1e-14);
    for (bool combined : {false, true}) {
      MfOptions o;
      o.combined = combined;
      // Longitudinal: at kappa = -SHx (the shifted origin); combined at alpha = 0 (Gxa = 1).
      const TireOutput x = mf_forces(m_, slip(fz, -t.shx, 0.0), o);
      const double ex = rel(x.d_dkappa.fx, t.kx);
      EXPECT_LT(ex, 1e-9) << "fz " << fz << " combined " << combined;
      worst_x = std::max(worst_x, ex);
      // Lateral: at tan(alpha) = -SHy; d/dalpha = d/dtan(alpha) (1 + SHy^2).
      const TireOutput y = mf_forces(m_, slip(fz, 0.0, std::atan(-t.shy)), o);
      const double ey = rel(y.d_dalpha.fy / (1.0 + t.shy * t.shy), t.ky);
      EXPECT_LT(ey, 1e-9) << "fz " << fz << " combined " << combined;
      worst_y = std::max(worst_y, ey);
    }
  }
  std::printf("[mf] %s: max rel err dFx/dkappa vs Kx %.2e, dFy/dalpha vs Ky %.2e\n", GetParam(),
              worst_x, worst_y);
}

TEST_P(TireMagicFormula, LargeSlipTendsToTheMagicFormulaAsymptote) {
  MfOptions o;
  o.combined = false;
  o.clamp_to_ranges = false;
  const double fz = m_[FNOMIN];
  const MfPureTerms t = mf_pure_terms(m_, fz, 0.0);
  ASSERT_LT(t.ex_pos, 1.0);
  ASSERT_LT(t.ex_neg, 1.0);
  // B k - E (B k - atan B k) -> infinity for E < 1: Fx -> +-Dx sin(Cx pi/2) + SVx.
  const double lim = t.dx * std::sin(t.cx * M_PI / 2);
  const double fp = mf_forces(m_, slip(fz, 1e7, 0.0), o).fx;
  const double fn = mf_forces(m_, slip(fz, -1e7, 0.0), o).fx;
  EXPECT_LT(rel(fp, lim + t.svx), 1e-6);
  EXPECT_LT(rel(fn, -lim + t.svx), 1e-6);
  std::printf("[mf] %s: Fx(1e7) %.6f vs Dx sin(Cx pi/2)+SVx %.6f (rel %.1e); peak Dx %.3f\n", GetParam(),
              fp, lim + t.svx, rel(fp, lim + t.svx), t.dx);
  // And the peak is Dx (+ SVx): the maximum over kappa.
  double peak = 0.0;
  for (double k = 0.0; k < 1.0; k += 1e-4) peak = std::max(peak, mf_forces(m_, slip(fz, k, 0.0), o).fx);
  EXPECT_NEAR(peak, t.dx + t.svx, 1e-4 * t.dx);
  // With clamping (default) the slip stops at KPUMAX.
  EXPECT_DOUBLE_EQ(mf_forces(m_, slip(fz, 50.0, 0.0)).fx, mf_forces(m_, slip(fz, m_[KPUMAX], 0.0)).fx);
}

TEST_P(TireMagicFormula, OddInSlipWhenTheCoefficientsAreSymmetric) {
  MagicFormula s = m_;
  // Longitudinal: odd about the shifted origin when PEX4 = 0 (the rest of the file as is).
  s.c[PEX4] = 0.0;
  MfOptions pure;
  pure.combined = false;
  const double fz = 0.8 * s[FNOMIN];
  const MfPureTerms t = mf_pure_terms(s, fz, 0.0);
  for (double u : {0.01, 0.05, 0.2, 0.8}) {
    const double a = mf_forces(s, slip(fz, -t.shx + u, 0.0), pure).fx - t.svx;
    const double b = mf_forces(s, slip(fz, -t.shx - u, 0.0), pure).fx - t.svx;
    EXPECT_NEAR(a, -b, 1e-9 * std::abs(a));
  }
  // Everything odd: no shifts, no asymmetric curvature, no residual torque.
  for (MfCoef k : {PHX1, PHX2, PVX1, PVX2, PHY1, PHY2, PHY3, PVY1, PVY2, PVY3, PVY4, PEY3, PEY4,
                   QHZ1, QHZ2, QHZ3, QHZ4, QEZ4, QEZ5, QDZ6, QDZ7, QDZ8, QDZ9, RHX1, RHY1, RHY2,
                   RVY1, RVY2, RVY3, RBY3, SSZ1, SSZ2, SSZ3, SSZ4}) {
    s.c[k] = 0.0;
  }
  for (double k : {0.02, 0.1, 0.4}) {
    for (double al : {0.01, 0.05, 0.2}) {
      const TireOutput p = mf_forces(s, slip(fz, k, al));
      const TireOutput q = mf_forces(s, slip(fz, -k, -al));
      const TireOutput r = mf_forces(s, slip(fz, k, -al));
      EXPECT_NEAR(q.fx, -p.fx, 1e-9 * std::abs(p.fx));
      EXPECT_NEAR(q.fy, -p.fy, 1e-9 * std::abs(p.fy));
      EXPECT_NEAR(r.fx, p.fx, 1e-9 * std::abs(p.fx));   // Fx even in alpha
      EXPECT_NEAR(r.fy, -p.fy, 1e-9 * std::abs(p.fy));  // Fy odd in alpha
      EXPECT_NEAR(r.mz, -p.mz, 1e-9 * std::abs(p.mz) + 1e-9);
    }
  }
  // TYDEX signs on the real file: Fy opposes alpha, Mz aligns at small slip.
  const TireOutput o = mf_forces(m_, slip(m_[FNOMIN], 0.0, 0.02));
  EXPECT_LT(o.fy, 0.0);
  EXPECT_GT(o.mz, 0.0);
}

TEST_P(TireMagicFormula, CombinedSlipStaysNearTheFrictionCircle) {
  const double fz = m_[FNOMIN];
  const MfPureTerms t = mf_pure_terms(m_, fz, 0.0);
  MfOptions pure;
  pure.combined = false;
  double worst = 0.0;
  for (double k = 0.0; k <= 1.0; k += 0.02) {
    double prev_fx = 1e300;
    for (double a = 0.0; a <= 0.5; a += 0.02) {
      const TireOutput c = mf_forces(m_, slip(fz, k, a));
      worst = std::max(worst, std::hypot(c.fx / t.dx, c.fy / t.dy));
      // Adding slip angle reduces the longitudinal force (Gxa <= 1, decreasing).
      if (k >= 0.05) {
        EXPECT_LE(std::abs(c.fx), std::abs(mf_forces(m_, slip(fz, k, 0.0), pure).fx) * (1 + 1e-9));
        EXPECT_LE(std::abs(c.fx), prev_fx + 1e-9);
        prev_fx = std::abs(c.fx);
      }
    }
  }
  // Lateral force falls with kappa at a fixed slip angle.
  const double fy0 = std::abs(mf_forces(m_, slip(fz, 0.0, 0.1)).fy);
  const double fy5 = std::abs(mf_forces(m_, slip(fz, 0.5, 0.1)).fy);
  EXPECT_LT(fy5, 0.6 * fy0);
  std::printf("[mf] %s: max |(Fx/Dx, Fy/Dy)| over kappa in [0,1], alpha in [0,0.5]: %.4f; "
              "Fy(0.1 rad) %.0f N -> %.0f N at kappa 0.5\n", GetParam(), worst, fy0, fy5);
  EXPECT_LT(worst, 1.1);
}

TEST_P(TireMagicFormula, PartialsMatchCentralDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto check = [&](const TireInput& in) {
    const TireOutput o = mf_forces(m_, in);
    auto fd = [&](auto set, double h) {
      TireInput p = in, q = in;
      set(p, h);
      set(q, -h);
      const TireOutput a = mf_forces(m_, p), b = mf_forces(m_, q);
      return TirePartials{(a.fx - b.fx) / (2 * h), (a.fy - b.fy) / (2 * h), (a.mz - b.mz) / (2 * h)};
    };
    auto near = [&](const TirePartials& x, const TirePartials& y, const char* w) {
      const double sc = 2e-5 * (std::abs(y.fx) + std::abs(y.fy) + m_[FNOMIN]);
      EXPECT_NEAR(x.fx, y.fx, sc) << w;
      EXPECT_NEAR(x.fy, y.fy, sc) << w;
      EXPECT_NEAR(x.mz, y.mz, 2e-5 * (std::abs(y.mz) + m_[FNOMIN] * m_[UNLOADED_RADIUS])) << w;
    };
    if (in.slip_given) {
      near(o.d_dkappa, fd([](TireInput& t, double h) { t.kappa += h; }, 1e-7), "kappa");
      near(o.d_dalpha, fd([](TireInput& t, double h) { t.alpha += h; }, 1e-7), "alpha");
    } else {
      near(o.d_dvx, fd([](TireInput& t, double h) { t.vx += h; }, 1e-6), "vx");
      near(o.d_dvy, fd([](TireInput& t, double h) { t.vy += h; }, 1e-6), "vy");
      near(o.d_domega, fd([](TireInput& t, double h) { t.omega += h; }, 1e-6), "omega");
    }
  };
  for (int i = 0; i < 200; ++i) {
    SCOPED_TRACE(i);
    const double fz = m_[FNOMIN] * (1.0 + 0.6 * u(rng));
    // Keep away from the sign switches (alpha_t = 0, kappa_x = 0) by a margin.
    double k = 0.4 * u(rng), a = 0.3 * u(rng);
    if (std::abs(k) < 0.01) k += 0.02;
    if (std::abs(a) < 0.02) a += 0.04;
    check(slip(fz, k, a, 0.03 * u(rng)));
    TireInput in;
    in.fz = fz;
    in.vx = 5.0 + 20.0 * std::abs(u(rng));
    in.vy = in.vx * std::tan(a);
    in.omega = in.vx * (1.0 + k) / m_[UNLOADED_RADIUS];
    in.gamma = 0.03 * u(rng);
    check(in);
  }
}

// The planar wheel's lean path gives mf_forces' numbers at zero slip angle and camber.
TEST_P(TireMagicFormula, LongitudinalOnlyEqualsTheFullModelAtZeroSlipAngle) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    TireInput in;
    in.fz = m_[FNOMIN] * (1.0 + 0.8 * u(rng));
    in.vx = i % 10 == 0 ? 0.2 * u(rng) : 20.0 * u(rng);  // some below VXLOW
    in.omega = in.vx / 0.3 * (1.0 + 0.3 * u(rng));
    in.mu_scale = 1.0 + 0.2 * u(rng);
    const TireOutput full = mf_forces(m_, in, {.combined = false});
    const TireOutput lean = mf_longitudinal(m_, in);
    ASSERT_DOUBLE_EQ(lean.fx, full.fx) << i;
    ASSERT_DOUBLE_EQ(lean.my, full.my) << i;
    ASSERT_DOUBLE_EQ(lean.kappa, full.kappa) << i;
    ASSERT_DOUBLE_EQ(lean.d_dvx.fx, full.d_dvx.fx) << i;
    ASSERT_DOUBLE_EQ(lean.d_domega.fx, full.d_domega.fx) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Files, TireMagicFormula,
                         ::testing::Values("mf_185_80R14.tir", "HMMWV_Pac02Tire.tir"),
                         [](const auto& info) {
                           return std::string(info.param).find("HMMWV") == 0 ? std::string("Hmmwv")
                                                                               : std::string("Mf185");
                         });

TEST(TireMagicFormulaRolling, My52FormAndMf61FormAgreeWhenQsy7IsOne) {
  MagicFormula m = load_magic_formula(data("mf_185_80R14.tir"));
  TireInput in;
  in.fz = 3000.0;
  in.vx = m[LONGVL];
  in.omega = in.vx / mf_pure_terms(m, in.fz, 0.0).re;  // free rolling
  const TireOutput a = mf_forces(m, in);
  // PAC2002: My = -R0 Fz (QSY1 + QSY2 Fx/Fz0 + QSY3 |Vx/V0| + QSY4 (Vx/V0)^4) LMY.
  EXPECT_NEAR(a.my, -m[UNLOADED_RADIUS] * in.fz * m[QSY1], 1e-9);
  m.version = MfVersion::mf61;
  m.c[QSY7] = 1.0;
  const TireOutput b = mf_forces(m, in);
  EXPECT_NEAR(b.my, a.my, 1e-9);
  in.vx = -in.vx;
  in.omega = -in.omega;
  EXPECT_NEAR(mf_forces(m, in).my, -a.my, 1e-9);  // opposes the rolling direction
}

TEST(TireMagicFormulaMf61, CorneringStiffnessUsesPky4AndTheCamberTerms) {
  MagicFormula m = load_magic_formula(data("mf_185_80R14.tir"));
  m.version = MfVersion::mf61;
  m.c[PKY4] = 1.9;
  m.c[PKY6] = -0.9;
  const double fz = 3000.0, g = 0.02;
  const MfPureTerms t = mf_pure_terms(m, fz, g);
  const double fz0 = m[FNOMIN] * m[LFZO], gs = std::sin(g);
  const double ky = m[PKY1] * fz0 * (1 - m[PKY3] * std::abs(gs)) *
                    std::sin(m[PKY4] * std::atan((fz / fz0) / (m[PKY2] + m[PKY5] * gs * gs)));
  EXPECT_LT(rel(t.ky, ky), 1e-14);
  const TireOutput y = mf_forces(m, slip(fz, 0.0, std::atan(-t.shy), g), MfOptions{false, true});
  EXPECT_LT(rel(y.d_dalpha.fy / (1 + t.shy * t.shy), ky), 1e-9);
}

TEST(TireMagicFormulaScaling, FrictionScaleScalesThePeaks) {
  const MagicFormula m = load_magic_formula(data("mf_185_80R14.tir"));
  const MfPureTerms a = mf_pure_terms(m, 3800.0, 0.0, 1.0), b = mf_pure_terms(m, 3800.0, 0.0, 0.5);
  EXPECT_NEAR(b.dx, 0.5 * a.dx, 1e-9);
  EXPECT_NEAR(b.dy, 0.5 * a.dy, 1e-9);
  EXPECT_NEAR(b.kx, a.kx, 1e-9);  // slip stiffness does not depend on friction
}

}  // namespace
}  // namespace twin::tire
