#pragma once
// ISO 8608 random road profiles.
//
// Displacement PSD (one-sided, in spatial frequency n, cycles/m):
//   Gd(n) = Gd(n0) (n / n0)^-w,  n0 = 0.1 cycles/m, w = 2 (waviness),
// with Gd(n0) the geometric mean of the class (ISO 8608:1995 / 2016, Table 1, in m^3):
//   A 16e-6, B 64e-6, C 256e-6, D 1024e-6, E 4096e-6, F 16384e-6, G 65536e-6, H 262144e-6
// (each class is a factor 4 above the previous one; the class limits are the geometric
// means between neighbouring classes).
//
// Generation (sum of cosines with seeded random phases, evaluated by one inverse FFT):
//   z(x) = sum_k a_k cos(2 pi n_k (x - x0) + phi_k),  a_k = sqrt(2 Gd(n_k) dn),
//   n_k = k dn, dn = 1 / L, for every k with n_min <= n_k <= n_max,
//   phi_k uniform in [0, 2 pi) from std::mt19937_64(seed) (53-bit mantissa of the raw
//   output, so the phases are the same on every platform).
// The profile is sampled at dx on [x0, x0 + L), L = N dx with N the power of two >= length
// / dx (the length is rounded up), and is periodic with period L; between samples z is
// interpolated linearly. The default band is the one ISO 8608 classifies over,
// [0.011, 2.83] cycles/m (wavelengths 91 m down to 0.35 m); the default dx = 0.05 m puts 7
// samples in the shortest wavelength (linear interpolation then loses 6 % of the PSD at
// n_max between samples; the samples themselves carry the exact line spectrum).
//
// Two tracks (left at y = +track_width / 2, right at y = -track_width / 2): the right
// track's component k is rho a_k cos(.. + phi_k) + sqrt(1 - rho^2) a_k cos(.. + psi_k) with
// psi_k independent phases: the same PSD on both tracks, coherence rho^2 at every n
// (rho = 1: identical tracks, rho = 0: uncorrelated). Across y the height is linear
// between the tracks and constant beyond them, up to half_width.
#include "twin/road/surface.hpp"

#include <cstdint>
#include <vector>

namespace twin::road {

enum class RoadClass { A, B, C, D, E, F, G, H };

inline constexpr double iso8608_n0 = 0.1;  // cycles/m

// Gd(n0) of a class, m^3 (geometric mean, table above).
double iso8608_gd_n0(RoadClass c);
// Gd(n) = Gd(n0) (n / n0)^-waviness, m^3.
double iso8608_psd(RoadClass c, double n, double waviness = 2.0);

struct Iso8608Params {
  RoadClass road_class = RoadClass::C;
  double waviness = 2.0;
  std::uint64_t seed = 1;
  double n_min = 0.011;        // cycles/m
  double n_max = 2.83;         // cycles/m
  double dx = 0.05;            // m, sample spacing (<= 1 / (2 n_max))
  double length = 1000.0;      // m (rounded up to N dx, N a power of two)
  double x0 = 0.0;             // m, start of the profile
  bool two_tracks = false;     // false: one track, the same across the width
  double track_width = 1.5;    // m, between left and right track (two_tracks only)
  double coherence_rho = 0.0;  // in [0, 1], left/right correlation (two_tracks only)
  double half_width = 2.0;     // m, road from y = -half_width to +half_width
  double mu = 1.0;
};

class Iso8608Surface final : public Surface {
 public:
  // Throws RoadError on a bad parameter (names it).
  explicit Iso8608Surface(const Iso8608Params& params);

  std::optional<SurfacePoint> query(double x, double y) const override;
  std::optional<double> height(double x, double y) const override;
  Bounds bounds() const override;

  // Samples z(x0 + i dx), i = 0..N-1 (one per track), m.
  const std::vector<double>& left() const { return left_; }
  const std::vector<double>& right() const { return two_tracks_ ? right_ : left_; }
  double dx() const { return dx_; }
  double length() const { return dx_ * static_cast<double>(left_.size()); }
  // Number of cosines per track.
  int components() const { return components_; }

 private:
  // Track height and dz/dx at x (inside [x0, x0 + L]).
  void track(const std::vector<double>& t, double x, double& z, double& dzdx) const;
  Iso8608Params params_;
  bool two_tracks_ = false;
  double dx_ = 0.05, x0_ = 0.0;
  int components_ = 0;
  std::vector<double> left_, right_;
};

}  // namespace twin::road
