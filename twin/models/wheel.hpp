#pragma once
// Wheel force elements: the contact of a wheel with a road surface (twin/road) and the
// tire forces there (twin/tire), as twin::mbs force elements over natural coordinates.
//
// Planar wheel (models of `dimension: 2`, x forward, y up; the road's x-z plane at the
// road coordinate y = road_y). The wheel is a planar body with its centre C and a rim
// point (any wheel-fixed point off the centre): the spin rate is the rate of the
// direction u = rim - C, omega = (u x du/dt) / |u|^2 (positive counterclockwise, so a
// wheel rolling forward, +x, spins at a negative rate).
//
// Vertical contact: a rigid ring of radius R on the road, with a radial spring-damper.
// The contact point p is the road point closest to C; the penetration is
// delta = R - |C - p| and the normal n = (C - p) / |C - p|; the normal force
// Fn = k delta + c d(delta)/dt, never pulling (Fn >= 0). On a longitudinal profile
// (ProfileSurface: the scooter track) p is found exactly on the profile's polyline, so
// the ring meets a step's edge before its centre is over it (geometric enveloping of a
// rigid ring; the tire's own enveloping is not modelled). On other surfaces p is the
// foot of C on the tangent plane under C (a single contact point following the road).
// Contact::point instead takes the road height straight under C with a vertical normal on
// every surface (the classic point follower: no enveloping, a step is felt only when
// the centre is over it), for comparison.
//
// Tangential force: in the road tangent t = (n_y, -n_x) (forward), from the tire law at
// load Fn, travel speed vx = t . dC/dt and rolling spin -omega: Magic Formula (pure
// longitudinal slip, .tir file) or TMeasy steady state; none gives rolling resistance
// only. The rolling-resistance moment My of the law (or f_r Fn R when the law has none)
// opposes the spin.
//
// Spatial wheel (models of `dimension: 3`, world x forward, y left, z up). The wheel is a
// spatial body with its centre C and two of its unit vectors: the axle a (pointing to the
// left of the direction of travel) and a rim direction e perpendicular to it. Spin about
// the axle: omega = (e x de/dt) . a (positive rolling forward). Or the wheel is a rotor on
// its knuckle (RotorSpin below), with no rim vector turning at the wheel's rate. Contact: the road's
// tangent plane under C (a single contact point following the road); the contact frame
// x = a x n / |a x n| (forward), y = n x x, and the wheel-plane radial z_w = x x a; the
// contact point P = C - d z_w where the plane is met, penetration R - d. Normal force as
// the planar wheel's, along n; tangential forces and moments from the tire law at load
// Fn, vx = x . dC/dt, vy = y . dC/dt, spin omega, camber 0 (not modelled yet): the force
// acts at P, the aligning moment about n, the rolling resistance about y. Generalized
// forces: F on C, and the moment M about C through the body's rotation,
// Q_a = M x a, Q_e = (M . a)(a x e).
// Contact::four_spheres (spatial wheels on a triangle-mesh road, as the seed car model):
// four spheres of radius r_s around the contact patch, their centres in the wheel's
// non-spinning frame at rho = R - r_s from C, at +-sphere_angle fore and aft of straight
// down (so each sphere touches the tire's outer circle there) and +-sphere_track/2 along
// the axle. Each is a radial spring-damper of stiffness/4 and damping/4 against the
// mesh's closest point (MeshSurface::closest_point): a wheel straddling a triangle edge
// or a step feels the mean of the surfaces under its patch instead of the one triangle
// under its centre. On flat ground the four deflect R (1 - cos sphere_angle) - r_s (1 -
// cos sphere_angle) = rho (1 - cos sphere_angle) less than the single-point contact (2.2
// mm for the defaults on a 0.289 m wheel), so the wheel sits that much lower. The tire law
// takes the sum of their normal forces as its load, the load-weighted mean normal for its
// frame, the load-weighted mean contact point as P.
//
// Errors: the spec is checked when the element is added (ModelError naming the label);
// during a run a wheel over no road (the surface answers "no road" under it) throws
// std::runtime_error naming the wheel, the position and the time, and so does a force
// that is not finite.
#include <memory>
#include <string>

#include "twin/mbs/model_builder.hpp"
#include "twin/road/surface.hpp"
#include "twin/tire/magic_formula.hpp"
#include "twin/tire/tmeasy.hpp"

namespace twin::models {

// The tangential force law of a wheel: at most one of the two.
struct TireLaw {
  std::shared_ptr<const tire::MagicFormula> magic_formula;
  std::shared_ptr<const tire::TmeasyModel> tmeasy;
  bool empty() const { return !magic_formula && !tmeasy; }
};

enum class Contact { ring, point, four_spheres };

struct WheelSpec {
  double radius = 0.0;              // m, unloaded radius of the contact ring (> 0)
  double stiffness = 0.0;           // N/m, radial (> 0)
  double damping = 0.0;             // N s/m, radial (>= 0)
  double rolling_resistance = 0.0;  // -, f_r when the tire law gives no My (My = f_r Fn R)
  double road_y = 0.0;              // m, planar wheels: the road's lateral coordinate of the wheel's track
  Contact contact = Contact::ring;  // planar: ring | point; spatial: ring (= tangent plane) | four_spheres
  double sphere_radius = 0.0;       // four_spheres: m (0: R / 2)
  double sphere_angle = 10.0 * 3.14159265358979323846 / 180.0;  // rad, fore and aft of straight down
  double sphere_track = 0.0;        // m, lateral distance of the sphere pairs (0: 0.3 R)
  std::shared_ptr<const road::Surface> road;  // required
  TireLaw tire;                                // empty: no tangential force
};

// Adds a spatial wheel: centre point, axle and rim unit vectors of the wheel body (moving;
// a perpendicular to e). road_y is not used; contact is the tangent plane (ring) or
// four_spheres (the road must then be a MeshSurface).
void add_spatial_wheel(mbs::ModelBuilder& b, const std::string& label, mbs::PointId centre, mbs::VectorId axle,
                       mbs::VectorId rim, const WheelSpec& spec);

// The wheel as a rotor on its carrier (ModelBuilder::add_rotor): the carrier's reference
// unit vector k (perpendicular to the axle) and the rotor's spin coordinate. Spin about
// the axle omega = theta' + (a x k) . k'; the moment about the axle acts on theta and,
// through the carrier's share of omega, on k.
struct RotorSpin {
  mbs::VectorId reference;
  mbs::CoordId spin;
};
void add_spatial_wheel(mbs::ModelBuilder& b, const std::string& label, mbs::PointId centre, mbs::VectorId axle,
                       const RotorSpin& rotor, const WheelSpec& spec);

// Adds the wheel at `centre` with the wheel-fixed point `rim` (both points of the wheel
// body; |rim - centre| fixed by it). Throws ModelError on a bad spec or a planar model
// missing.
void add_planar_wheel(mbs::ModelBuilder& b, const std::string& label, mbs::PointId centre, mbs::PointId rim,
                      const WheelSpec& spec);

// The contact of a ring with a road in the x-z plane at y = road_y: the closest road
// point to the centre (xc, zc) within the radius. Exposed for tests and outputs.
struct RingContact {
  bool touching = false;
  double distance = 0.0;       // |C - p|, m (when touching)
  double px = 0.0, pz = 0.0;   // contact point p
  double nx = 0.0, nz = 1.0;   // unit normal from p to C
  double mu = 1.0;             // road friction scale at p
};
// Throws std::runtime_error (naming `label`) when the road has no answer under the wheel.
RingContact ring_contact(const road::Surface& road, double road_y, double xc, double zc, double radius,
                         const std::string& label, Contact mode = Contact::ring);

}  // namespace twin::models
