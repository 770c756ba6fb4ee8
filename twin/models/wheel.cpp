#include "twin/models/wheel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "twin/road/mesh.hpp"
#include "twin/road/profile.hpp"

namespace twin::models {
namespace {

using mbs::ModelError;

std::string num(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

// Closest point of segment [a, b] to c (x-z plane).
void closest_on_segment(double ax, double az, double bx, double bz, double cx, double cz, double& px, double& pz) {
  const double ex = bx - ax, ez = bz - az, ee = ex * ex + ez * ez;
  double s = ee > 0 ? ((cx - ax) * ex + (cz - az) * ez) / ee : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  px = ax + s * ex;
  pz = az + s * ez;
}

[[noreturn]] void no_road(const std::string& label, double x, double y) {
  throw std::runtime_error("wheel '" + label + "': no road under the wheel at x = " + num(x) + " m, y = " + num(y) +
                           " m (outside the road surface or in a hole of it)");
}

// Rolling-resistance moment and the tangential force of a tire law, for a planar wheel.
struct Tangential {
  double fx = 0.0;       // N, along t
  double dfx_dvs = 0.0;  // dFx/d(vx) at fixed spin: the slip-velocity derivative
  double my = 0.0;       // N m, rolling resistance, opposing the rolling spin (>= 0 magnitude)
  double kappa = 0.0;    // -, the longitudinal slip the law used
};

Tangential tangential(const TireLaw& law, double fz, double vx, double omega_roll, double mu, double fr, double R) {
  Tangential out;
  if (law.empty()) {
    out.my = fr * fz * R;
    return out;
  }
  tire::TireInput in;
  in.fz = fz;
  in.vx = vx;
  in.omega = omega_roll;
  in.mu_scale = mu;
  const tire::TireOutput o = law.magic_formula ? tire::mf_longitudinal(*law.magic_formula, in)
                                               : tire::tmeasy_steady(*law.tmeasy, in);
  out.fx = o.fx;
  out.dfx_dvs = o.d_dvx.fx;
  out.kappa = o.kappa;
  out.my = o.my != 0.0 ? std::abs(o.my) : fr * fz * R;
  return out;
}

// What a wheel reports (Force::report): the contact forces in the contact frame (x
// forward, y left, z the road normal; on the wheel) and the slips of the tire law.
struct WheelReport {
  double fx = 0.0, fy = 0.0, fz = 0.0, mz = 0.0, kappa = 0.0, alpha = 0.0;
};

class PlanarWheel final : public mbs::Force {
 public:
  PlanarWheel(WheelSpec s) : s_(std::move(s)) {}

  void evaluate(const mbs::EvalContext& x, double* Q, double* K, double* C) const override { apply(x, Q, K, C, nullptr); }
  // Out of contact every quantity is zero.
  std::vector<Quantity> quantities() const override {
    std::vector<Quantity> q = {{"Fx", "N"}, {"Fz", "N"}};
    if (!s_.tire.empty()) q.push_back({"slip_ratio", "1"});
    return q;
  }
  void report(const mbs::EvalContext& x, double* out) const override {
    WheelReport r;
    apply(x, nullptr, nullptr, nullptr, &r);
    out[0] = r.fx;
    out[1] = r.fz;
    if (!s_.tire.empty()) out[2] = r.kappa;
  }

 private:
  // The contact's generalized forces (Q, K, C may be null) and, when asked, its report.
  void apply(const mbs::EvalContext& x, double* Q, double* K, double* C, WheelReport* rep) const {
    const int* d = dofs_.data();
    const double cx = x.q[d[0]], cz = x.q[d[1]], ux = x.q[d[2]] - cx, uz = x.q[d[3]] - cz;
    const double vcx = x.qd[d[0]], vcz = x.qd[d[1]], dux = x.qd[d[2]] - vcx, duz = x.qd[d[3]] - vcz;
    const RingContact c = ring_contact(*s_.road, s_.road_y, cx, cz, s_.radius, label_, s_.contact);
    if (!c.touching) return;
    const double delta = s_.radius - c.distance;
    const double delta_rate = -(c.nx * vcx + c.nz * vcz);
    const double fn = s_.stiffness * delta + s_.damping * delta_rate;
    if (fn <= 0.0) return;  // the ring leaves the road faster than the spring pushes: no pull
    // Spin: omega = (u x du) / |u|^2; g = d(omega)/d(du) = (-uz, ux) / |u|^2.
    const double uu = ux * ux + uz * uz;
    const double gx = -uz / uu, gz = ux / uu;
    const double omega = gx * dux + gz * duz;
    const double tx = c.nz, tz = -c.nx;  // road tangent, forward
    const double vx = tx * vcx + tz * vcz;
    const Tangential tt = tangential(s_.tire, fn, vx, -omega, c.mu, s_.rolling_resistance, s_.radius);
    // Rolling resistance opposes the spin; tanh over 0.01 rad/s stands for sign(omega).
    const double tau_rr = -tt.my * std::tanh(omega / 0.01);
    // The normal force passes through C; the tangential force acts at p = C - dist n, i.e.
    // at C plus the moment dist * Fx about z; both moments act on the wheel through u.
    const double tau = c.distance * tt.fx + tau_rr;
    const double Fx = fn * c.nx + tt.fx * tx, Fz = fn * c.nz + tt.fx * tz;
    if (!std::isfinite(Fx) || !std::isfinite(Fz) || !std::isfinite(tau))
      throw std::runtime_error("wheel '" + label_ + "': the contact force is not finite at t = " + num(x.t) +
                               " s (Fn " + num(fn) + " N, Fx " + num(tt.fx) + " N)");
    if (rep) {
      rep->fx = tt.fx;
      rep->fz = fn;
      rep->kappa = tt.kappa;
    }
    if (!Q) return;
    Q[0] += Fx - tau * gx;
    Q[1] += Fz - tau * gz;
    Q[2] += tau * gx;
    Q[3] += tau * gz;
    // Tangents (symmetric, as the solvers take them): the radial spring and damper along
    // n at C; the tire's slip damping along w = (t - dist g on C, dist g on the rim),
    // the direction both its force and its slip velocity move along (exact for d = Re).
    const double n[2] = {c.nx, c.nz};
    if (K) add_outer(K, n, s_.stiffness);
    if (C) {
      add_outer(C, n, s_.damping);
      const double k = -tt.dfx_dvs;
      if (k > 0.0) {
        const double w[4] = {tx - c.distance * gx, tz - c.distance * gz, c.distance * gx, c.distance * gz};
        for (int i = 0; i < 4; ++i)
          for (int j = 0; j < 4; ++j) C[i * 4 + j] += k * w[i] * w[j];
      }
    }
  }

 private:
  // M[0..1][0..1] (the centre's columns) += a n n^T.
  static void add_outer(double* M, const double* n, double a) {
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) M[i * 4 + j] += a * n[i] * n[j];
  }
  WheelSpec s_;
};

using V3 = Eigen::Vector3d;

class SpatialWheel final : public mbs::Force {
 public:
  // rotor: dofs C, a, k, theta (a rotor's spin on the carrier's reference vector k);
  // else C, a, e (a wheel body's rim vector).
  SpatialWheel(WheelSpec s, bool rotor) : s_(std::move(s)), rotor_(rotor) {
    if (s_.contact == Contact::four_spheres) mesh_ = dynamic_cast<const road::MeshSurface*>(s_.road.get());
  }

  // TMeasy keeps its contact-patch deflection (xe, ye) as the element's state.
  int state_size() const override { return s_.tire.tmeasy ? 2 : 0; }
  void advance_state(const mbs::EvalContext& x, double* st) const override {
    double end[2] = {0.0, 0.0};  // out of contact the patch relaxes
    contact(x, st, end, nullptr, nullptr, nullptr);
    st[0] = end[0];
    st[1] = end[1];
  }
  void evaluate(const mbs::EvalContext& x, double* Q, double* K, double* C) const override {
    const double* st = x.force_state && s_.tire.tmeasy ? x.force_state + state_offset() : nullptr;
    contact(x, st, nullptr, Q, K, C);
  }
  // Out of contact every quantity is zero.
  std::vector<Quantity> quantities() const override {
    std::vector<Quantity> q = {{"Fx", "N"}, {"Fy", "N"}, {"Fz", "N"}, {"Mz", "N*m"}};
    if (!s_.tire.empty()) q.insert(q.end(), {{"slip_ratio", "1"}, {"slip_angle", "rad"}});
    return q;
  }
  void report(const mbs::EvalContext& x, double* out) const override {
    const double* st = x.force_state && s_.tire.tmeasy ? x.force_state + state_offset() : nullptr;
    WheelReport r;
    contact(x, st, nullptr, nullptr, nullptr, nullptr, &r);
    out[0] = r.fx;
    out[1] = r.fy;
    out[2] = r.fz;
    out[3] = r.mz;
    if (!s_.tire.empty()) out[4] = r.kappa, out[5] = r.alpha;
  }

 private:
  // The contact at x; with a TMeasy state `st` (at the start of the step): during a step
  // (x.dt > 0) the forces at its end from one semi-implicit deflection step, written to
  // `end` when given; outside a step the forces of the current deflection. Without a
  // state: the steady-state law. Q, K, C may be null (a state update only); rep, when
  // given, receives the contact's forces and slips.
  void contact(const mbs::EvalContext& x, const double* st, double* end, double* Q, double* K, double* C,
               WheelReport* rep = nullptr) const {
    const int* d = dofs_.data();
    auto vec = [&](const double* v, int k) { return V3(v[d[k]], v[d[k + 1]], v[d[k + 2]]); };
    // e: the rim vector, or the carrier's reference vector k of a rotor.
    const V3 c = vec(x.q, 0), a = vec(x.q, 3), e = vec(x.q, 6);
    const V3 vc = vec(x.qd, 0), de = vec(x.qd, 6);
    const int nd = rotor_ ? 10 : 9;
    const auto road = s_.road->query(c.x(), c.y());
    if (!road) no_road(label_, c.x(), c.y());
    // M[nd x nd] += k w w^T over the first n entries of w.
    const auto add = [nd](double* M, const double* w, int n, double k) {
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) M[i * nd + j] += k * w[i] * w[j];
    };
    // The normal contact: load fn, frame (n, xc, yc, zw), contact point P = C + pc, the
    // normal force fnv and its moment about C.
    V3 n = road->normal;
    double fn = 0.0;
    V3 fnv = V3::Zero(), mn = V3::Zero(), pc = V3::Zero();
    if (mesh_) {  // four spheres
      V3 x0 = a.cross(n);
      if (x0.norm() < 1e-6)
        throw std::runtime_error("wheel '" + label_ + "': the axle is normal to the road at t = " + num(x.t) + " s");
      x0.normalize();
      const V3 z0 = x0.cross(a);
      const double rs = sphere_radius(), rho = s_.radius - rs, half = 0.5 * sphere_track();
      const double ks = s_.stiffness / 4, cs = s_.damping / 4;
      V3 psum = V3::Zero();
      for (int i = 0; i < 4; ++i) {
        const double phi = (i & 1 ? 1.0 : -1.0) * s_.sphere_angle;
        const V3 sc = c + rho * (std::sin(phi) * x0 - std::cos(phi) * z0) + (i & 2 ? half : -half) * a;
        const auto hit = mesh_->closest_point(sc, rs);
        if (!hit || !(hit->distance > 1e-12)) continue;
        const V3 nk = (sc - hit->point) / hit->distance;
        const double fk = ks * (rs - hit->distance) - cs * vc.dot(nk);
        if (!(fk > 0.0)) continue;
        fn += fk;
        fnv += fk * nk;
        mn += (hit->point - c).cross(fk * nk);
        psum += fk * (hit->point - c);
        const double nn[3] = {nk.x(), nk.y(), nk.z()};
        if (K) add(K, nn, 3, ks);
        if (C) add(C, nn, 3, cs);
      }
      if (!(fn > 0.0)) return;
      n = fnv.normalized();
      pc = psum / fn;
    }
    V3 xc = a.cross(n);
    const double xn = xc.norm();
    if (xn < 1e-6)
      throw std::runtime_error("wheel '" + label_ + "': the axle is normal to the road at t = " + num(x.t) + " s");
    xc /= xn;
    const V3 yc = n.cross(xc), zw = xc.cross(a);
    double dist = -pc.dot(zw);  // C's distance from the contact point along the wheel plane
    if (!mesh_) {  // the tangent plane under C
      const double h = (c.z() - road->z) * n.z();  // C above the tangent plane through (xc, yc, z)
      const double zn = zw.dot(n);
      if (!(zn > 0.1)) return;  // wheel lying on its side: no rolling contact
      dist = h / zn;
      const double delta = s_.radius - dist;
      if (!(delta > 0.0)) return;
      fn = s_.stiffness * delta - s_.damping * vc.dot(n);
      if (fn <= 0.0) return;
      pc = -dist * zw;
      fnv = fn * n;
      mn = pc.cross(fnv);
      const double nn[3] = {n.x(), n.y(), n.z()};
      if (K) add(K, nn, 3, s_.stiffness);
      if (C) add(C, nn, 3, s_.damping);
    }
    // Spin about the axle: the rim's rate, or the rotor's relative rate plus the
    // carrier's about the axle, (a x k) . k' (twin/mbs/rotor.hpp).
    const double omega = rotor_ ? x.qd[d[9]] + a.cross(e).dot(de) : e.cross(de).dot(a);
    tire::TireInput in;
    in.fz = fn;
    in.vx = xc.dot(vc);
    in.vy = yc.dot(vc);
    in.omega = omega;
    in.mu_scale = road->mu;
    tire::TireOutput o;
    if (s_.tire.magic_formula) {
      o = tire::mf_forces(*s_.tire.magic_formula, in);
    } else if (s_.tire.tmeasy && st && x.dt > 0.0) {
      tire::TmeasyState ts{st[0], st[1]};
      o = tire::tmeasy_step(*s_.tire.tmeasy, in, ts, x.dt);
      if (end) end[0] = ts.xe, end[1] = ts.ye;
    } else if (s_.tire.tmeasy && st) {
      o = tire::tmeasy_dynamic(*s_.tire.tmeasy, in, tire::TmeasyState{st[0], st[1]}).out;
    } else if (s_.tire.tmeasy) {
      o = tire::tmeasy_steady(*s_.tire.tmeasy, in);
    }
    else o.my = -s_.rolling_resistance * fn * s_.radius * std::tanh(omega / 0.01);
    if (!s_.tire.empty() && o.my == 0.0) o.my = -s_.rolling_resistance * fn * s_.radius * std::tanh(omega / 0.01);
    const V3 ft = o.fx * xc + o.fy * yc;  // tangential, at P
    const V3 F = fnv + ft;
    const V3 M = mn + pc.cross(ft) + o.mz * n + o.my * yc;
    if (!F.allFinite() || !M.allFinite())
      throw std::runtime_error("wheel '" + label_ + "': the contact force is not finite at t = " + num(x.t) +
                               " s (Fn " + num(fn) + " N, Fx " + num(o.fx) + " N, Fy " + num(o.fy) + " N)");
    if (rep) *rep = WheelReport{o.fx, o.fy, fn, o.mz, o.kappa, o.alpha};
    if (!Q) return;
    // The moment about the axle turns the rim (Q_e = (M . a) a x e), or the rotor and,
    // through the rate it adds to omega, the carrier's reference vector (Q_theta = M . a,
    // Q_k = (M . a) a x k).
    const V3 qa = M.cross(a), qe = M.dot(a) * a.cross(e);
    for (int k = 0; k < 3; ++k) {
      Q[k] += F[k];
      Q[3 + k] += qa[k];
      Q[6 + k] += qe[k];
    }
    if (rotor_) Q[9] += M.dot(a);
    // Tangents (symmetric): radial springs and dampers along their normals at C (above);
    // the lateral slip damping along y at C; the longitudinal slip damping along w = (x on
    // C, -dist a x e on the rim vector), the direction its force and its slip velocity
    // both move along.
    if (C) {
      const double ky = -o.d_dvy.fy;
      if (ky > 0.0) {
        const double yy[3] = {yc.x(), yc.y(), yc.z()};
        add(C, yy, 3, ky);
      }
      const double kx = -o.d_dvx.fx;
      if (kx > 0.0) {
        const V3 ae = a.cross(e);
        const double w[10] = {xc.x(), xc.y(), xc.z(), 0, 0, 0, -dist * ae.x(), -dist * ae.y(), -dist * ae.z(), -dist};
        add(C, w, nd, kx);
      }
    }
  }

 private:
  double sphere_radius() const { return s_.sphere_radius > 0.0 ? s_.sphere_radius : 0.5 * s_.radius; }
  double sphere_track() const { return s_.sphere_track > 0.0 ? s_.sphere_track : 0.3 * s_.radius; }
  WheelSpec s_;
  bool rotor_ = false;
  const road::MeshSurface* mesh_ = nullptr;  // four-sphere contact: the road's mesh
};

void check_spec(const std::string& what, const WheelSpec& s) {
  if (!(s.radius > 0.0) || !std::isfinite(s.radius)) throw ModelError(what + ": radius must be positive, got " + num(s.radius));
  if (!(s.stiffness > 0.0) || !std::isfinite(s.stiffness))
    throw ModelError(what + ": stiffness must be positive (N/m), got " + num(s.stiffness));
  if (!(s.damping >= 0.0) || !std::isfinite(s.damping))
    throw ModelError(what + ": damping must be >= 0 (N s/m), got " + num(s.damping));
  if (!(s.rolling_resistance >= 0.0) || !std::isfinite(s.rolling_resistance))
    throw ModelError(what + ": rolling_resistance must be >= 0, got " + num(s.rolling_resistance));
  if (!s.road) throw ModelError(what + ": no road");
  if (s.tire.magic_formula && s.tire.tmeasy) throw ModelError(what + ": give one tire law, not two");
}

}  // namespace

RingContact ring_contact(const road::Surface& road, double road_y, double xc, double zc, double radius,
                         const std::string& label, Contact mode) {
  RingContact c;
  if (mode == Contact::point) {
    const auto p = road.query(xc, road_y);
    if (!p) no_road(label, xc, road_y);
    const double dist = zc - p->z;
    if (!(dist < radius)) return c;
    c.touching = true;
    c.distance = dist;
    c.px = xc;
    c.pz = p->z;
    c.mu = p->mu;
    return c;
  }
  if (const auto* profile = dynamic_cast<const road::ProfileSurface*>(&road)) {
    const auto& X = profile->x();
    const auto& Z = profile->z();
    const road::Bounds bb = profile->bounds();
    if (!(xc >= X.front() && xc <= X.back()) || road_y < bb.y_min || road_y > bb.y_max) no_road(label, xc, road_y);
    // Segments that reach into [xc - R, xc + R].
    std::size_t i = static_cast<std::size_t>(std::upper_bound(X.begin(), X.end(), xc - radius) - X.begin());
    i = i > 0 ? i - 1 : 0;
    double best = std::numeric_limits<double>::infinity();
    for (; i + 1 < X.size() && X[i] <= xc + radius; ++i) {
      double px, pz;
      closest_on_segment(X[i], Z[i], X[i + 1], Z[i + 1], xc, zc, px, pz);
      const double dd = (xc - px) * (xc - px) + (zc - pz) * (zc - pz);
      if (dd < best) best = dd, c.px = px, c.pz = pz;
    }
    const double dist = std::sqrt(best);
    if (!(dist < radius)) return c;
    if (dist <= 1e-12) no_road(label, xc, road_y);  // the centre on the road: nothing to push along
    c.touching = true;
    c.distance = dist;
    c.nx = (xc - c.px) / dist;
    c.nz = (zc - c.pz) / dist;
    if (const auto p = profile->query(c.px, road_y)) c.mu = p->mu;
    return c;
  }
  const auto p = road.query(xc, road_y);
  if (!p) no_road(label, xc, road_y);
  const double nl = std::hypot(p->normal.x(), p->normal.z());
  const double nx = p->normal.x() / nl, nz = p->normal.z() / nl;
  const double dist = (zc - p->z) * nz;  // from C to the tangent plane through (xc, z)
  if (!(dist < radius)) return c;
  c.touching = true;
  c.distance = dist;
  c.nx = nx;
  c.nz = nz;
  c.px = xc - dist * nx;
  c.pz = zc - dist * nz;
  c.mu = p->mu;
  return c;
}

void add_planar_wheel(mbs::ModelBuilder& b, const std::string& label, mbs::PointId centre, mbs::PointId rim,
                      const WheelSpec& s) {
  const std::string what = "wheel '" + label + "'";
  if (b.dim() != 2) throw ModelError(what + ": a planar wheel needs a planar model (dimension: 2)");
  check_spec(what, s);
  const mbs::PointInfo& pc = b.point(centre);
  const mbs::PointInfo& pr = b.point(rim);
  if (pc.fixed || pr.fixed) throw ModelError(what + ": the centre and the rim point must be moving points of the wheel body");
  if ((pr.position - pc.position).norm() < 1e-6)
    throw ModelError(what + ": the rim point must be off the centre (it gives the wheel's spin)");
  auto w = std::make_unique<PlanarWheel>(s);
  w->set_dofs({b.point_coord(centre, 0).index, b.point_coord(centre, 1).index, b.point_coord(rim, 0).index,
               b.point_coord(rim, 1).index});
  w->set_label(label);
  b.add_force(std::move(w));
}

namespace {
// Checks a spatial wheel's spec and its centre and axle; dofs C, a.
std::vector<int> spatial_wheel_dofs(mbs::ModelBuilder& b, const std::string& what, mbs::PointId centre,
                                    mbs::VectorId axle, const WheelSpec& s) {
  if (b.dim() != 3) throw ModelError(what + ": a spatial wheel needs a spatial model (dimension: 3)");
  check_spec(what, s);
  if (b.point(centre).fixed || b.vector(axle).fixed)
    throw ModelError(what + ": the centre and the axle must be moving entities of the wheel (or its carrier)");
  if (s.contact == Contact::point) throw ModelError(what + ": contact 'point' is for planar wheels (spatial: ring or four_spheres)");
  if (s.contact == Contact::four_spheres) {
    if (!dynamic_cast<const road::MeshSurface*>(s.road.get()))
      throw ModelError(what + ": four_spheres contact needs a triangle-mesh road (road: {type: mesh, file: ...})");
    if (!(s.sphere_radius >= 0.0 && s.sphere_radius < s.radius))
      throw ModelError(what + ": sphere_radius must be below the wheel radius, got " + num(s.sphere_radius));
    if (!(s.sphere_angle >= 0.0 && s.sphere_angle < 1.2))
      throw ModelError(what + ": sphere_angle must be in [0, 1.2) rad, got " + num(s.sphere_angle));
    if (!(s.sphere_track >= 0.0 && s.sphere_track < 2.0 * s.radius))
      throw ModelError(what + ": sphere_track must be in [0, 2 R), got " + num(s.sphere_track));
  }
  std::vector<int> dofs;
  for (int k = 0; k < 3; ++k) dofs.push_back(b.point_coord(centre, k).index);
  for (int k = 0; k < 3; ++k) dofs.push_back(b.vector_coord(axle, k).index);
  return dofs;
}
}  // namespace

void add_spatial_wheel(mbs::ModelBuilder& b, const std::string& label, mbs::PointId centre, mbs::VectorId axle,
                       mbs::VectorId rim, const WheelSpec& s) {
  const std::string what = "wheel '" + label + "'";
  std::vector<int> dofs = spatial_wheel_dofs(b, what, centre, axle, s);
  const mbs::VectorInfo& ve = b.vector(rim);
  if (ve.fixed) throw ModelError(what + ": the rim vector must be a moving unit vector of the wheel body");
  if (std::abs(b.vector(axle).direction.dot(ve.direction)) > 1e-6)
    throw ModelError(what + ": the rim vector must be perpendicular to the axle");
  for (int k = 0; k < 3; ++k) dofs.push_back(b.vector_coord(rim, k).index);
  auto w = std::make_unique<SpatialWheel>(s, false);
  w->set_dofs(std::move(dofs));
  w->set_label(label);
  b.add_force(std::move(w));
}

void add_spatial_wheel(mbs::ModelBuilder& b, const std::string& label, mbs::PointId centre, mbs::VectorId axle,
                       const RotorSpin& rotor, const WheelSpec& s) {
  const std::string what = "wheel '" + label + "'";
  std::vector<int> dofs = spatial_wheel_dofs(b, what, centre, axle, s);
  const mbs::VectorInfo& vk = b.vector(rotor.reference);
  if (vk.fixed || std::abs(b.vector(axle).direction.dot(vk.direction)) > 1e-9)
    throw ModelError(what + ": the rotor's reference vector must be a moving unit vector perpendicular to the axle");
  for (int k = 0; k < 3; ++k) dofs.push_back(b.vector_coord(rotor.reference, k).index);
  dofs.push_back(rotor.spin.index);
  auto w = std::make_unique<SpatialWheel>(s, true);
  w->set_dofs(std::move(dofs));
  w->set_label(label);
  b.add_force(std::move(w));
}

}  // namespace twin::models
