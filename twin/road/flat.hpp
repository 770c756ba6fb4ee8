#pragma once
// A flat (possibly inclined) road plane:
//   z(x, y) = z0 + tan(slope) (x - x_ref) + tan(bank) (y - y_ref)
// slope: angle of the road about -y (positive: uphill in +x), rad, |slope| < pi/2;
// bank: angle about +x (positive: the left side, +y, higher), rad, |bank| < pi/2.
// The normal is constant, (-tan(slope), -tan(bank), 1) normalized; mu is constant.
#include "twin/road/surface.hpp"

namespace twin::road {

struct FlatParams {
  double z0 = 0.0;        // height at (x_ref, y_ref), m
  double slope = 0.0;     // longitudinal inclination, rad
  double bank = 0.0;      // lateral inclination, rad
  double x_ref = 0.0;     // m
  double y_ref = 0.0;     // m
  double mu = 1.0;        // friction scale
  Bounds bounds{};        // where there is road (default: everywhere)
};

class FlatSurface final : public Surface {
 public:
  // Throws RoadError when an angle is not in (-pi/2, pi/2), mu < 0 or the bounds are empty.
  explicit FlatSurface(const FlatParams& params = {});

  std::optional<SurfacePoint> query(double x, double y) const override;
  std::optional<double> height(double x, double y) const override;
  Bounds bounds() const override { return params_.bounds; }

 private:
  FlatParams params_;
  double dzdx_ = 0.0, dzdy_ = 0.0;
  Eigen::Vector3d normal_{0.0, 0.0, 1.0};
};

}  // namespace twin::road
