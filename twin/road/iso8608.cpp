#include "twin/road/iso8608.hpp"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <string>

namespace twin::road {

double iso8608_gd_n0(RoadClass c) {
  // 16e-6 m^3 for class A, times 4 per class.
  return 16e-6 * std::pow(4.0, static_cast<int>(c));
}

double iso8608_psd(RoadClass c, double n, double waviness) {
  return iso8608_gd_n0(c) * std::pow(n / iso8608_n0, -waviness);
}

namespace {
double phase(std::mt19937_64& rng) {
  return 2.0 * std::numbers::pi * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}
}  // namespace

Iso8608Surface::Iso8608Surface(const Iso8608Params& p) : params_{p} {
  auto bad = [](const std::string& what) { throw RoadError{"Iso8608Surface: " + what}; };
  if (!(p.n_min > 0.0) || !(p.n_max > p.n_min)) bad("need 0 < n_min < n_max");
  if (!(p.dx > 0.0) || !(p.dx <= 0.5 / p.n_max)) bad("dx must be in (0, 1 / (2 n_max)]");
  if (!(p.length > 0.0) || !(p.length >= 1.0 / p.n_min)) bad("length must be >= 1 / n_min");
  if (!(p.coherence_rho >= 0.0 && p.coherence_rho <= 1.0)) bad("coherence_rho must be in [0, 1]");
  if (p.two_tracks && !(p.track_width > 0.0)) bad("track_width must be > 0");
  if (!(p.half_width > 0.0)) bad("half_width must be > 0");
  if (p.two_tracks && !(p.half_width >= p.track_width / 2)) bad("half_width must be >= track_width / 2");
  if (!(p.waviness > 0.0)) bad("waviness must be > 0");
  if (!(p.mu >= 0.0)) bad("mu must be >= 0");
  if (p.length / p.dx > 1 << 26) bad("length / dx exceeds 2^26 samples");
  two_tracks_ = p.two_tracks;
  dx_ = p.dx;
  x0_ = p.x0;
  std::size_t n = 1;
  while (static_cast<double>(n) * p.dx < p.length) n <<= 1;
  const double length = static_cast<double>(n) * p.dx;
  const double dn = 1.0 / length;

  std::mt19937_64 rng{p.seed};
  std::vector<std::complex<double>> spec_l(n), spec_r(n);
  const double rho = p.coherence_rho, rho_c = std::sqrt(1.0 - rho * rho);
  for (std::size_t k = 1; k < n / 2; ++k) {
    const double nk = static_cast<double>(k) * dn;
    if (nk < p.n_min || nk > p.n_max) continue;
    const double a = std::sqrt(2.0 * iso8608_psd(p.road_class, nk, p.waviness) * dn);
    const double phi = phase(rng);
    const double psi = phase(rng);  // drawn for one track too: a track's phases do not depend on two_tracks
    spec_l[k] = std::polar(a, phi);
    spec_r[k] = rho * std::polar(a, phi) + rho_c * std::polar(a, psi);
    ++components_;
  }
  // z_j = Re sum_k X_k exp(2 pi i k j / N); Eigen's inverse FFT divides by N.
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> out;
  auto synth = [&](const std::vector<std::complex<double>>& spec, std::vector<double>& z) {
    fft.inv(out, spec);
    z.resize(n);
    for (std::size_t j = 0; j < n; ++j) z[j] = out[j].real() * static_cast<double>(n);
  };
  synth(spec_l, left_);
  if (two_tracks_) synth(spec_r, right_);
}

Bounds Iso8608Surface::bounds() const {
  return {x0_, x0_ + length(), -params_.half_width, params_.half_width};
}

void Iso8608Surface::track(const std::vector<double>& t, double x, double& z, double& dzdx) const {
  const double s = (x - x0_) / dx_;
  const std::size_t n = t.size();
  std::size_t i = static_cast<std::size_t>(s);
  if (i >= n) i = n - 1;
  const double f = s - static_cast<double>(i);
  const double z0 = t[i], z1 = t[(i + 1) % n];  // periodic: sample N is sample 0
  z = z0 + f * (z1 - z0);
  dzdx = (z1 - z0) / dx_;
}

std::optional<double> Iso8608Surface::height(double x, double y) const {
  if (!bounds().contains(x, y)) return std::nullopt;
  double zl, dl;
  track(left_, x, zl, dl);
  if (!two_tracks_) return zl;
  double zr, dr;
  track(right_, x, zr, dr);
  const double w = std::clamp(y / params_.track_width + 0.5, 0.0, 1.0);  // 0 right, 1 left
  return zr + w * (zl - zr);
}

std::optional<SurfacePoint> Iso8608Surface::query(double x, double y) const {
  if (!bounds().contains(x, y)) return std::nullopt;
  double zl, dl;
  track(left_, x, zl, dl);
  if (!two_tracks_) return SurfacePoint{zl, normal_from_gradient(dl, 0.0), params_.mu};
  double zr, dr;
  track(right_, x, zr, dr);
  const double s = y / params_.track_width + 0.5;
  const double w = std::clamp(s, 0.0, 1.0);
  const double dzdy = (s > 0.0 && s < 1.0) ? (zl - zr) / params_.track_width : 0.0;
  return SurfacePoint{zr + w * (zl - zr), normal_from_gradient(dr + w * (dl - dr), dzdy), params_.mu};
}

}  // namespace twin::road
