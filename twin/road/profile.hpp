#pragma once
// Longitudinal profile tables: z depends on x only (a road that is the same across its
// width), z(x) piecewise linear through the table (x_i, z_i):
//   z(x) = z_i + (z_{i+1} - z_i) (x - x_i) / (x_{i+1} - x_i),   x_i <= x < x_{i+1}
// normal = (-dz/dx, 0, 1) normalized with dz/dx of the segment that holds x (at a table
// point, the segment that starts there; at the last point, the last segment).
// There is road for x in [x_0, x_last] and y in [y_min, y_max] (default: all y).
#include "twin/road/surface.hpp"

#include <vector>

namespace twin::road {

class ProfileSurface final : public Surface {
 public:
  // x strictly increasing, at least 2 points, all finite; throws RoadError otherwise
  // (naming the index). mu >= 0.
  ProfileSurface(std::vector<double> x, std::vector<double> z, double mu = 1.0,
                 double y_min = -std::numeric_limits<double>::infinity(),
                 double y_max = std::numeric_limits<double>::infinity());

  std::optional<SurfacePoint> query(double x, double y) const override;
  std::optional<double> height(double x, double y) const override;
  Bounds bounds() const override { return {x_.front(), x_.back(), y_min_, y_max_}; }

  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& z() const { return z_; }

 private:
  std::size_t segment(double x) const;  // i with x_i <= x < x_{i+1} (clamped to the last)
  std::vector<double> x_, z_;
  double mu_ = 1.0, y_min_, y_max_;
};

// How a step's edges go up and down.
enum class EdgeShape {
  sharp,    // a straight ramp: z rises linearly over edge_length (a chamfer)
  rounded,  // a half-cosine ramp over edge_length, z = h (1 - cos(pi s / e)) / 2,
            // tabulated with 16 segments (slope continuous at both ends of the ramp)
};

// The seed scooter track (DESIGN.md): seven rectangular steps 2 mm high and 8 cm long,
// spaced 65 cm. Geometry, for step k = 0..count-1 starting at s_k = first_step_x + k pitch:
//   z = 0                          x <  s_k
//   ramp up over edge_length       s_k <= x < s_k + e
//   z = height (the plateau)       s_k + e <= x <= s_k + e + plateau_length
//   ramp down over edge_length     ... up to s_k + 2 e + plateau_length
//   z = 0                          until the next step.
// The plateau length is the flat top (8 cm); the step's foot print is plateau + 2 e.
// The table runs from x_start to x_end (flat before and after). Width: the y range.
struct ScooterTrackParams {
  int count = 7;                 // number of steps
  double height = 0.002;         // m
  double plateau_length = 0.08;  // m, flat top of each step
  double pitch = 0.65;           // m, from the start of one step to the start of the next
  double edge_length = 0.001;    // m, horizontal length of each ramp (> 0)
  EdgeShape edge = EdgeShape::sharp;
  double first_step_x = 2.0;     // m, start of the first ramp
  double x_start = 0.0;          // m, where the track begins
  double x_end = 10.0;           // m, where the track ends
  double y_min = -std::numeric_limits<double>::infinity();  // m
  double y_max = std::numeric_limits<double>::infinity();   // m
  double mu = 1.0;
};

// Throws RoadError if the steps overlap or do not fit in [x_start, x_end].
ProfileSurface make_scooter_track(const ScooterTrackParams& params = {});

}  // namespace twin::road
