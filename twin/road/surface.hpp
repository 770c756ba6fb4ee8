#pragma once
// twin/road: road surfaces behind one query interface.
//
// Frame: the world frame of the twin, x forward along the track, y to the left, z up;
// SI units (m, rad). Every surface answers, at a horizontal position (x, y):
//   - the height z of the road surface,
//   - the unit normal n (n.z() > 0, pointing out of the road, "up"),
//   - the friction scale mu (dimensionless, multiplies the tire's nominal friction),
// or "no road here" (std::nullopt). No surface ever answers a silent 0 or NaN.
//
// Contract for every implementation:
//   - queries are const, thread-safe (no mutable state, no caches) and allocate nothing;
//   - bounds() is an axis-aligned x-y box that contains every (x, y) where a query can
//     answer; outside it the answer is always std::nullopt (inside it may still be
//     std::nullopt: holes, NaN regions of a CRG file, a curved road's outside).
//   - constructors and loaders throw RoadError on bad user input, naming the file and
//     line, or the parameter.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

namespace twin::road {

// Bad user input: a file that does not parse, an inconsistent parameter. what() names
// the file and line ("path:line: message") or the parameter ("FlatSurface: slope ...").
class RoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What a surface answers at (x, y).
struct SurfacePoint {
  double z = 0.0;                              // height of the surface, m (world z)
  Eigen::Vector3d normal{0.0, 0.0, 1.0};       // unit normal, world frame, normal.z() > 0
  double mu = 1.0;                             // friction scale, dimensionless
};

// Axis-aligned x-y box, m. Infinite extents are allowed (a flat road without limits).
struct Bounds {
  double x_min = -std::numeric_limits<double>::infinity();
  double x_max = std::numeric_limits<double>::infinity();
  double y_min = -std::numeric_limits<double>::infinity();
  double y_max = std::numeric_limits<double>::infinity();
  bool contains(double x, double y) const {
    return x >= x_min && x <= x_max && y >= y_min && y <= y_max;
  }
};

// The one query interface of road surfaces (see the contract above).
class Surface {
 public:
  virtual ~Surface() = default;

  // Height, normal and friction at (x, y) (m, world frame), or std::nullopt where there
  // is no road.
  virtual std::optional<SurfacePoint> query(double x, double y) const = 0;

  // Height only (m); the same z as query() where query() answers. Implementations
  // override it when the height is cheaper than the normal.
  virtual std::optional<double> height(double x, double y) const {
    const auto p = query(x, y);
    if (!p) return std::nullopt;
    return p->z;
  }

  // Where the surface may answer (see the contract above).
  virtual Bounds bounds() const = 0;

  // The first surface point straight below (x, y, z_from): the surface of a height field
  // when its height is <= z_from, else std::nullopt. Meshes override it (several layers).
  virtual std::optional<SurfacePoint> ray_down(double x, double y, double z_from) const {
    auto p = query(x, y);
    if (!p || p->z > z_from) return std::nullopt;
    return p;
  }
};

// The unit normal of a height field z(x, y) from its gradient (dz/dx, dz/dy).
inline Eigen::Vector3d normal_from_gradient(double dzdx, double dzdy) {
  return Eigen::Vector3d{-dzdx, -dzdy, 1.0}.normalized();
}

}  // namespace twin::road
