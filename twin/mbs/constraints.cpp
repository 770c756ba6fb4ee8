#include "twin/mbs/constraints.hpp"

#include <cmath>
#include <type_traits>

namespace twin::mbs {

void Constraint::time_derivatives(const EvalContext& /*x*/, double* phi_t, double* phi_tt) const {
  for (int r = 0; r < rows(); ++r) phi_t[r] = phi_tt[r] = 0.0;
}

namespace {
const Vec3 kZ(0.0, 0.0, 1.0);
// Gradients of the planar scalar cross product a_x b_y - a_y b_x.
Vec3 cross_grad_a(const Vec3& b) { return {b.y(), -b.x(), 0.0}; }
Vec3 cross_grad_b(const Vec3& a) { return {-a.y(), a.x(), 0.0}; }
double cross_z(const Vec3& a, const Vec3& b) { return a.x() * b.y() - a.y() * b.x(); }
}  // namespace

// ---- a = 0 --------------------------------------------------------------------------
void LinearConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  const Vec3 v = a_.value(x.q);
  const int n = cols();
  for (int r = 0; r < a_.dim; ++r) {
    phi[r] = v[r];
    if (jac) a_.add_gradient(Vec3::Unit(r), jac + r * n);
  }
}

void LinearConstraint::jdot_qd(const EvalContext& /*x*/, double* out) const {
  for (int r = 0; r < a_.dim; ++r) out[r] = 0.0;
}

// ---- a . b = value ------------------------------------------------------------------
DotConstraint::DotConstraint(LocalExpr a, LocalExpr b, double value, bool same)
    : a_(std::move(a)), b_(std::move(b)), value_(value), same_(same) {
  // A bar between two moving points (two terms) or from a fixed one (one term: the
  // second is then a zero-weight copy of the first).
  const auto& t = a_.terms;
  if (same_ && (t.size() == 1 || t.size() == 2) && t.front().scalar && t.back().scalar) {
    bar_ = true;
    col0_ = t.front().col;
    coord0_ = t.front().coord;
    s0_ = t.front().s;
    col1_ = t.back().col;
    coord1_ = t.back().coord;
    s1_ = t.size() == 2 ? t.back().s : 0.0;
  }
}

void DotConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  if (bar_) {
    // (the dimension as a constant: the loops unroll)
    auto bar = [&](auto dim_constant) {
      constexpr int dim = decltype(dim_constant)::value;
      const double* p0 = x.q + coord0_;
      const double* p1 = x.q + coord1_;
      double v[dim], sq = 0.0;
      for (int j = 0; j < dim; ++j) {
        v[j] = a_.constant[j] + s0_ * p0[j] + s1_ * p1[j];
        sq += v[j] * v[j];
      }
      phi[0] = sq - value_;
      if (!jac) return;
      for (int j = 0; j < dim; ++j) {
        jac[col0_ + j] += 2.0 * s0_ * v[j];
        jac[col1_ + j] += 2.0 * s1_ * v[j];
      }
    };
    if (a_.dim == 2)
      bar(std::integral_constant<int, 2>{});
    else
      bar(std::integral_constant<int, 3>{});
    return;
  }
  const Vec3 a = a_.value(x.q);
  const Vec3 b = same_ ? a : b_.value(x.q);
  phi[0] = a.dot(b) - value_;
  if (!jac) return;
  if (same_) {
    a_.add_gradient(2.0 * a, jac);
  } else {
    a_.add_gradient(b, jac);
    b_.add_gradient(a, jac);
  }
}

void DotConstraint::jdot_qd(const EvalContext& x, double* out) const {
  if (bar_) {
    const double* v0 = x.qd + coord0_;
    const double* v1 = x.qd + coord1_;
    const double vx = s0_ * v0[0] + s1_ * v1[0], vy = s0_ * v0[1] + s1_ * v1[1];
    const double vz = a_.dim == 3 ? s0_ * v0[2] + s1_ * v1[2] : 0.0;
    out[0] = 2.0 * (vx * vx + vy * vy + vz * vz);
    return;
  }
  const Vec3 ad = a_.rate(x.qd);
  out[0] = 2.0 * ad.dot(same_ ? ad : b_.rate(x.qd));
}

// ---- a x b = 0 ----------------------------------------------------------------------
void CrossConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  const Vec3 a = a_.value(x.q), b = b_.value(x.q);
  if (a_.dim == 2) {
    phi[0] = cross_z(a, b);
    if (jac) {
      a_.add_gradient(cross_grad_a(b), jac);
      b_.add_gradient(cross_grad_b(a), jac);
    }
    return;
  }
  const Vec3 c = a.cross(b);
  const int n = cols();
  for (int r = 0; r < 3; ++r) {
    phi[r] = c[r];
    if (jac) {
      // e_r . (a x b) = a . (b x e_r) = b . (e_r x a)
      a_.add_gradient(b.cross(Vec3::Unit(r)), jac + r * n);
      b_.add_gradient(Vec3::Unit(r).cross(a), jac + r * n);
    }
  }
}

void CrossConstraint::jdot_qd(const EvalContext& x, double* out) const {
  const Vec3 ad = a_.rate(x.qd), bd = b_.rate(x.qd);
  if (a_.dim == 2) {
    out[0] = 2.0 * cross_z(ad, bd);
    return;
  }
  const Vec3 c = 2.0 * ad.cross(bd);
  for (int r = 0; r < 3; ++r) out[r] = c[r];
}

// ---- relative angle ------------------------------------------------------------------
// T = (a x b) . n and D = a . b; Phi = T cos(theta) - D sin(theta).
void AngleConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  if (fixed_from_) {
    const double ax = a_.constant[0], ay = a_.constant[1];
    double bx = b_.constant[0], by = b_.constant[1];
    for (const auto& t : b_.terms) {
      bx += t.s * x.q[t.coord];
      by += t.s * x.q[t.coord + 1];
    }
    double c, s;
    x.cos_sin(theta_coord_, c, s);
    const double D = ax * bx + ay * by, T = ax * by - ay * bx;
    phi[0] = T * c - D * s;
    if (jac) {
      const double gx = -c * ay - s * ax, gy = c * ax - s * ay;  // dPhi/db
      for (const auto& t : b_.terms) {
        jac[t.col] += t.s * gx;
        jac[t.col + 1] += t.s * gy;
      }
      jac[theta_col_] += -T * s - D * c;
    }
    return;
  }
  const Vec3 a = a_.value(x.q), b = b_.value(x.q);
  double c, s;
  x.cos_sin(theta_coord_, c, s);
  const double D = a.dot(b);
  double T;
  if (n_) {
    const Vec3 n = n_->value(x.q);
    T = n.dot(a.cross(b));
    if (jac) {
      a_.add_gradient(c * b.cross(n) - s * b, jac);
      b_.add_gradient(c * n.cross(a) - s * a, jac);
      n_->add_gradient(c * a.cross(b), jac);
    }
  } else {
    T = cross_z(a, b);
    if (jac) {
      a_.add_gradient(c * cross_grad_a(b) - s * b, jac);
      b_.add_gradient(c * cross_grad_b(a) - s * a, jac);
    }
  }
  phi[0] = T * c - D * s;
  if (jac) jac[theta_col_] += -T * s - D * c;
}

void AngleConstraint::jdot_qd(const EvalContext& x, double* out) const {
  // Phi'' minus its terms in second derivatives (those are Phi_q qdd).
  if (fixed_from_) {  // a constant: its rates vanish, and so do T2 and D2
    const double ax = a_.constant[0], ay = a_.constant[1];
    double bx = b_.constant[0], by = b_.constant[1], bdx = 0.0, bdy = 0.0;
    for (const auto& t : b_.terms) {
      bx += t.s * x.q[t.coord];
      by += t.s * x.q[t.coord + 1];
      bdx += t.s * x.qd[t.coord];
      bdy += t.s * x.qd[t.coord + 1];
    }
    double c, s;
    x.cos_sin(theta_coord_, c, s);
    const double thd = x.qd[theta_coord_];
    const double D = ax * bx + ay * by, T = ax * by - ay * bx;
    const double Dd = ax * bdx + ay * bdy, Td = ax * bdy - ay * bdx;
    out[0] = -2.0 * thd * (s * Td + c * Dd) - thd * thd * (T * c - D * s);
    return;
  }
  const Vec3 a = a_.value(x.q), b = b_.value(x.q);
  const Vec3 ad = a_.rate(x.qd), bd = b_.rate(x.qd);
  const double thd = x.qd[theta_coord_];
  double c, s;
  x.cos_sin(theta_coord_, c, s);
  const double D = a.dot(b), Dd = ad.dot(b) + a.dot(bd), D2 = 2.0 * ad.dot(bd);
  double T, Td, T2;
  if (n_) {
    const Vec3 n = n_->value(x.q), nd = n_->rate(x.qd);
    T = n.dot(a.cross(b));
    Td = ad.dot(b.cross(n)) + a.dot(bd.cross(n)) + a.dot(b.cross(nd));
    T2 = 2.0 * (ad.dot(bd.cross(n)) + ad.dot(b.cross(nd)) + a.dot(bd.cross(nd)));
  } else {
    T = cross_z(a, b);
    Td = cross_z(ad, b) + cross_z(a, bd);
    T2 = 2.0 * cross_z(ad, bd);
  }
  out[0] = c * T2 - s * D2 - 2.0 * thd * (s * Td + c * Dd) - thd * thd * (T * c - D * s);
}

// ---- relative distance ---------------------------------------------------------------
void DistanceConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  const Vec3 d = d_.value(x.q);
  const double s = x.q[s_coord_];
  if (n_) {
    const Vec3 n = n_->value(x.q);
    phi[0] = d.dot(n) / ln_ - s;
    if (jac) {
      d_.add_gradient(n / ln_, jac);
      n_->add_gradient(d / ln_, jac);
      jac[s_col_] += -1.0;
    }
  } else {
    phi[0] = d.squaredNorm() - s * s;
    if (jac) {
      d_.add_gradient(2.0 * d, jac);
      jac[s_col_] += -2.0 * s;
    }
  }
}

void DistanceConstraint::jdot_qd(const EvalContext& x, double* out) const {
  const Vec3 dd = d_.rate(x.qd);
  if (n_) {
    out[0] = 2.0 * dd.dot(n_->rate(x.qd)) / ln_;
  } else {
    const double sd = x.qd[s_coord_];
    out[0] = 2.0 * dd.squaredNorm() - 2.0 * sd * sd;
  }
}

// ---- sliding link ----------------------------------------------------------------------
void SlidingLinkConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  const Vec3 u = u_.value(x.q);
  const double r = x.q[r_coord_];
  const Vec3 d = e_.value(x.q) - r * u;
  phi[0] = d.squaredNorm() - l2_;
  if (!jac) return;
  e_.add_gradient(2.0 * d, jac);
  u_.add_gradient(-2.0 * r * d, jac);
  jac[r_col_] += -2.0 * d.dot(u);
}

// Phi'' = 2 d'.d' + 2 d.d'', d'' = e'' - r'' u - 2 r' u' - r u'': all but the qdd terms.
void SlidingLinkConstraint::jdot_qd(const EvalContext& x, double* out) const {
  const Vec3 u = u_.value(x.q), ud = u_.rate(x.qd);
  const double r = x.q[r_coord_], rd = x.qd[r_coord_];
  const Vec3 d = e_.value(x.q) - r * u;
  const Vec3 dd = e_.rate(x.qd) - rd * u - r * ud;
  out[0] = 2.0 * dd.squaredNorm() - 4.0 * rd * d.dot(ud);
}

// ---- driver ----------------------------------------------------------------------------
void DriverConstraint::evaluate(const EvalContext& x, double* phi, double* jac) const {
  const TimeValue f = f_(x.t, x.input_value, x.input_rate, x.input_accel);
  phi[0] = x.q[coord_] - f.value;
  if (jac) jac[0] += 1.0;
}

void DriverConstraint::jdot_qd(const EvalContext& /*x*/, double* out) const { out[0] = 0.0; }

void DriverConstraint::time_derivatives(const EvalContext& x, double* phi_t, double* phi_tt) const {
  const TimeValue f = f_(x.t, x.input_value, x.input_rate, x.input_accel);
  phi_t[0] = -f.rate;
  phi_tt[0] = -f.accel;
}

}  // namespace twin::mbs
