#include "twin/road/profile.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace twin::road {

ProfileSurface::ProfileSurface(std::vector<double> x, std::vector<double> z, double mu,
                               double y_min, double y_max)
    : x_{std::move(x)}, z_{std::move(z)}, mu_{mu}, y_min_{y_min}, y_max_{y_max} {
  if (x_.size() != z_.size())
    throw RoadError{"ProfileSurface: x has " + std::to_string(x_.size()) + " points, z " +
                    std::to_string(z_.size())};
  if (x_.size() < 2) throw RoadError{"ProfileSurface: at least 2 points needed"};
  for (std::size_t i = 0; i < x_.size(); ++i) {
    if (!std::isfinite(x_[i]) || !std::isfinite(z_[i]))
      throw RoadError{"ProfileSurface: point " + std::to_string(i) + " is not finite"};
    if (i > 0 && !(x_[i] > x_[i - 1]))
      throw RoadError{"ProfileSurface: x must increase strictly (point " + std::to_string(i) + ")"};
  }
  if (!(mu_ >= 0.0)) throw RoadError{"ProfileSurface: mu must be >= 0"};
  if (!(y_min_ <= y_max_)) throw RoadError{"ProfileSurface: y_min > y_max"};
}

std::size_t ProfileSurface::segment(double x) const {
  const auto it = std::upper_bound(x_.begin(), x_.end(), x);
  const auto i = static_cast<std::size_t>(it - x_.begin());
  return std::min(i == 0 ? 0 : i - 1, x_.size() - 2);
}

std::optional<double> ProfileSurface::height(double x, double y) const {
  if (!(x >= x_.front() && x <= x_.back() && y >= y_min_ && y <= y_max_)) return std::nullopt;
  const std::size_t i = segment(x);
  const double t = (x - x_[i]) / (x_[i + 1] - x_[i]);
  return z_[i] + t * (z_[i + 1] - z_[i]);
}

std::optional<SurfacePoint> ProfileSurface::query(double x, double y) const {
  if (!(x >= x_.front() && x <= x_.back() && y >= y_min_ && y <= y_max_)) return std::nullopt;
  const std::size_t i = segment(x);
  const double dzdx = (z_[i + 1] - z_[i]) / (x_[i + 1] - x_[i]);
  return SurfacePoint{z_[i] + dzdx * (x - x_[i]), normal_from_gradient(dzdx, 0.0), mu_};
}

ProfileSurface make_scooter_track(const ScooterTrackParams& p) {
  if (p.count < 1) throw RoadError{"make_scooter_track: count must be >= 1"};
  if (!(p.edge_length > 0.0)) throw RoadError{"make_scooter_track: edge_length must be > 0"};
  if (!(p.plateau_length > 0.0)) throw RoadError{"make_scooter_track: plateau_length must be > 0"};
  const double footprint = p.plateau_length + 2.0 * p.edge_length;
  if (p.count > 1 && !(p.pitch > footprint))
    throw RoadError{"make_scooter_track: pitch must exceed plateau_length + 2 edge_length"};
  const double last_end = p.first_step_x + (p.count - 1) * p.pitch + footprint;
  if (!(p.first_step_x > p.x_start) || !(last_end < p.x_end))
    throw RoadError{"make_scooter_track: the steps must lie inside (x_start, x_end)"};
  std::vector<double> x{p.x_start}, z{0.0};
  auto ramp = [&](double x0, bool up) {
    const int n = p.edge == EdgeShape::sharp ? 1 : 16;
    for (int j = 1; j <= n; ++j) {
      const double s = static_cast<double>(j) / n;
      const double f = p.edge == EdgeShape::sharp ? s : 0.5 * (1.0 - std::cos(std::numbers::pi * s));
      x.push_back(x0 + s * p.edge_length);
      z.push_back(p.height * (up ? f : 1.0 - f));
    }
  };
  for (int k = 0; k < p.count; ++k) {
    const double s = p.first_step_x + k * p.pitch;
    x.push_back(s);
    z.push_back(0.0);
    ramp(s, true);
    x.push_back(s + p.edge_length + p.plateau_length);  // end of the plateau
    z.push_back(p.height);
    ramp(s + p.edge_length + p.plateau_length, false);
  }
  x.push_back(p.x_end);
  z.push_back(0.0);
  return ProfileSurface{std::move(x), std::move(z), p.mu, p.y_min, p.y_max};
}

}  // namespace twin::road
