#include "twin/road/flat.hpp"

#include <cmath>
#include <numbers>

namespace twin::road {

FlatSurface::FlatSurface(const FlatParams& params) : params_{params} {
  const double lim = std::numbers::pi / 2.0;
  if (!(std::abs(params.slope) < lim)) throw RoadError{"FlatSurface: slope must be in (-pi/2, pi/2) rad"};
  if (!(std::abs(params.bank) < lim)) throw RoadError{"FlatSurface: bank must be in (-pi/2, pi/2) rad"};
  if (!(params.mu >= 0.0)) throw RoadError{"FlatSurface: mu must be >= 0"};
  if (!(params.bounds.x_min <= params.bounds.x_max) || !(params.bounds.y_min <= params.bounds.y_max))
    throw RoadError{"FlatSurface: bounds are empty (min > max)"};
  if (!std::isfinite(params.z0)) throw RoadError{"FlatSurface: z0 must be finite"};
  dzdx_ = std::tan(params.slope);
  dzdy_ = std::tan(params.bank);
  normal_ = normal_from_gradient(dzdx_, dzdy_);
}

std::optional<double> FlatSurface::height(double x, double y) const {
  if (!params_.bounds.contains(x, y)) return std::nullopt;
  return params_.z0 + dzdx_ * (x - params_.x_ref) + dzdy_ * (y - params_.y_ref);
}

std::optional<SurfacePoint> FlatSurface::query(double x, double y) const {
  const auto z = height(x, y);
  if (!z) return std::nullopt;
  return SurfacePoint{*z, normal_, params_.mu};
}

}  // namespace twin::road
