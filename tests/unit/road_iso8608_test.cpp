// ISO 8608 random profiles: class table, Welch PSD against Gd(n), variance, seeds, tracks.
#include "twin/road/iso8608.hpp"

#include <gtest/gtest.h>
#include <unsupported/Eigen/FFT>

#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <vector>

namespace twin::road {
namespace {

// One-sided Welch PSD (Hann window, 50 % overlap) of samples z spaced dx: G(k df),
// df = 1 / (m dx), in m^3 for z in m.
std::vector<double> welch(const std::vector<double>& z, double dx, std::size_t m) {
  std::vector<double> w(m), g(m / 2 + 1, 0.0), seg(m);
  double w2 = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    w[j] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(j) / static_cast<double>(m));
    w2 += w[j] * w[j];
  }
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spec;
  int count = 0;
  for (std::size_t start = 0; start + m <= z.size(); start += m / 2, ++count) {
    for (std::size_t j = 0; j < m; ++j) seg[j] = w[j] * z[start + j];
    fft.fwd(spec, seg);
    for (std::size_t k = 0; k <= m / 2; ++k) g[k] += std::norm(spec[k]);
  }
  for (std::size_t k = 0; k <= m / 2; ++k) g[k] *= 2.0 * dx / (w2 * count);
  return g;
}

TEST(RoadIso8608, ClassTable) {
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::A), 16e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::B), 64e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::C), 256e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::D), 1024e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::E), 4096e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::F), 16384e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::G), 65536e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoadClass::H), 262144e-6);
  EXPECT_DOUBLE_EQ(iso8608_psd(RoadClass::C, 0.1), 256e-6);
  EXPECT_NEAR(iso8608_psd(RoadClass::C, 1.0), 256e-6 / 100.0, 1e-18);
}

// The Welch PSD of the generated samples integrated over third-octave bands equals the
// integral of Gd(n) over the same bands (within 10 %), and a log-log fit gives w = 2.
TEST(RoadIso8608, WelchPsdMatchesGd) {
  Iso8608Params p;
  p.road_class = RoadClass::C;
  p.seed = 42;
  p.length = 26000.0;  // -> 2^19 samples, 26214.4 m: 63 Welch segments of 819.2 m
  const Iso8608Surface s{p};
  ASSERT_EQ(s.left().size(), 1u << 19);
  const std::size_t m = 16384;  // df = 1.22e-3 cycles/m
  const auto g = welch(s.left(), s.dx(), m);
  const double df = 1.0 / (static_cast<double>(m) * s.dx());
  double worst = 0.0, worst_high = 0.0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  int bands = 0;
  for (double n1 = 0.04; n1 * std::pow(2.0, 1.0 / 3.0) <= 2.5; n1 *= std::pow(2.0, 1.0 / 3.0)) {
    const double n2 = n1 * std::pow(2.0, 1.0 / 3.0);
    double measured = 0.0;
    for (std::size_t k = 1; k < g.size(); ++k) {
      const double n = static_cast<double>(k) * df;
      if (n >= n1 && n < n2) measured += g[k] * df;
    }
    // integral of Gd(n0) (n / n0)^-2 from n1 to n2
    const double expected = iso8608_gd_n0(p.road_class) * iso8608_n0 * iso8608_n0 * (1.0 / n1 - 1.0 / n2);
    const double err = measured / expected - 1.0;
    worst = std::max(worst, std::abs(err));
    // Tolerance: the Hann window's leakage from the steep n^-2 slope inflates the lowest
    // bands (few Welch bins per band); above 0.08 cycles/m the estimate's scatter is < 6 %.
    const double tol = n1 < 0.08 ? 0.12 : 0.06;
    if (n1 >= 0.08) worst_high = std::max(worst_high, std::abs(err));
    EXPECT_NEAR(err, 0.0, tol) << "band " << n1 << ".." << n2 << " cycles/m";
    const double lx = std::log(std::sqrt(n1 * n2)), ly = std::log(measured / (n2 - n1));
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
    ++bands;
  }
  const double slope = (bands * sxy - sx * sy) / (bands * sxx - sx * sx);
  std::printf("[ PSD ] %d third-octave bands 0.04..2.5 cycles/m: worst band error %.1f %% (%.1f %% above 0.08), fitted w = %.3f\n",
              bands, 100.0 * worst, 100.0 * worst_high, -slope);
  EXPECT_NEAR(-slope, 2.0, 0.05);
}

// The periodogram of the whole (periodic) profile has exactly one line per bin n_k = k / L
// in the band, of power Gd(n_k) dn: the synthesis is exact, the Welch test above is the
// statistical check.
TEST(RoadIso8608, PeriodogramLinesAreExact) {
  Iso8608Params p;
  p.road_class = RoadClass::D;
  p.length = 500.0;
  const Iso8608Surface s{p};
  const auto n = s.left().size();
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spec;
  fft.fwd(spec, s.left());
  const double dn = 1.0 / s.length();
  double worst = 0.0;
  int lines = 0;
  for (std::size_t k = 1; k < n / 2; ++k) {
    const double nk = static_cast<double>(k) * dn;
    const double power = 2.0 * std::norm(spec[k]) / (static_cast<double>(n) * static_cast<double>(n));  // a_k^2 / 2
    if (nk < p.n_min || nk > p.n_max) {
      EXPECT_LT(power, 1e-20) << nk;
      continue;
    }
    worst = std::max(worst, std::abs(power / (iso8608_psd(p.road_class, nk) * dn) - 1.0));
    ++lines;
  }
  EXPECT_EQ(lines, s.components());
  EXPECT_LT(worst, 1e-9);
}

// Parseval: the variance of the samples is the sum of a_k^2 / 2, close to the integral of
// Gd over [n_min, n_max].
TEST(RoadIso8608, VarianceMatchesBandIntegral) {
  Iso8608Params p;
  p.road_class = RoadClass::B;
  const Iso8608Surface s{p};
  double mean = 0.0, var = 0.0;
  for (double z : s.left()) mean += z;
  mean /= static_cast<double>(s.left().size());
  for (double z : s.left()) var += (z - mean) * (z - mean);
  var /= static_cast<double>(s.left().size());
  const double expected = 64e-6 * 0.01 * (1.0 / p.n_min - 1.0 / p.n_max);
  EXPECT_NEAR(var / expected, 1.0, 0.05);
  EXPECT_NEAR(mean, 0.0, 1e-12);
  EXPECT_GT(s.components(), 1000);
}

TEST(RoadIso8608, SeededReproducibility) {
  Iso8608Params p;
  p.length = 200.0;
  p.seed = 7;
  const Iso8608Surface a{p}, b{p};
  EXPECT_EQ(a.left(), b.left());
  p.seed = 8;
  const Iso8608Surface c{p};
  EXPECT_NE(a.left(), c.left());
  // A track's phases do not depend on whether a second track is generated.
  p.seed = 7;
  p.two_tracks = true;
  const Iso8608Surface d{p};
  EXPECT_EQ(a.left(), d.left());
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ab += a[i] * b[i], aa += a[i] * a[i], bb += b[i] * b[i];
  return ab / std::sqrt(aa * bb);
}

TEST(RoadIso8608, TwoTracksCorrelation) {
  Iso8608Params p;
  p.two_tracks = true;
  p.track_width = 1.4;
  p.half_width = 1.5;
  p.coherence_rho = 1.0;
  EXPECT_NEAR(correlation(Iso8608Surface{p}.left(), Iso8608Surface{p}.right()), 1.0, 1e-12);
  p.coherence_rho = 0.0;
  const Iso8608Surface u{p};
  EXPECT_NEAR(correlation(u.left(), u.right()), 0.0, 0.1);
  p.coherence_rho = 0.6;
  const Iso8608Surface h{p};
  EXPECT_NEAR(correlation(h.left(), h.right()), 0.6, 0.1);
  // Heights on the tracks, linear between them, constant beyond, no road past half_width.
  const double x = 123.4567;
  const double zl = *h.height(x, 0.7), zr = *h.height(x, -0.7);
  EXPECT_NEAR(*h.height(x, 0.0), 0.5 * (zl + zr), 1e-15);
  EXPECT_NEAR(*h.height(x, 1.2), zl, 1e-15);
  EXPECT_FALSE(h.height(x, 1.6));
  EXPECT_FALSE(h.height(-0.1, 0.0));
  EXPECT_FALSE(h.height(h.length() + 0.1, 0.0));
  // The samples are the heights at the grid points; the normal is unit and up.
  EXPECT_NEAR(*h.height(10 * h.dx(), 0.7), h.left()[10], 1e-15);
  const auto q = h.query(x, 0.3);
  ASSERT_TRUE(q);
  EXPECT_NEAR(q->normal.norm(), 1.0, 1e-14);
  EXPECT_GT(q->normal.z(), 0.0);
}

TEST(RoadIso8608, RejectsBadParameters) {
  Iso8608Params p;
  p.dx = 0.5;  // > 1 / (2 n_max)
  EXPECT_THROW(Iso8608Surface{p}, RoadError);
  p = {};
  p.coherence_rho = 1.5;
  EXPECT_THROW(Iso8608Surface{p}, RoadError);
}

}  // namespace
}  // namespace twin::road
