// Elastic connectors: the point-to-point spring-damper, the spring-damper on a scalar
// coordinate, and the linear bushing.
#include <cmath>
#include <memory>

#include "twin/mbs/forces.hpp"

namespace twin::mbs {

namespace {

// The scalar law shared by both spring-dampers: tension f(delta, rate) = preload +
// k delta (or the table) + c rate (or the table), with its two slopes.
struct SpringLaw {
  double k = 0.0, c = 0.0, preload = 0.0;
  std::optional<Table> of_deflection, of_rate;

  double elastic(double delta) const {
    return preload + (of_deflection ? (*of_deflection)(delta) : k * delta);
  }
  double elastic_slope(double delta) const {
    return of_deflection ? of_deflection->slope(delta) : k;
  }
  double viscous(double rate) const { return of_rate ? (*of_rate)(rate) : c * rate; }
  double viscous_slope(double rate) const { return of_rate ? of_rate->slope(rate) : c; }
  // Energy stored at deflection delta (zero at delta = 0): the integral of elastic().
  double energy(double delta) const {
    return preload * delta +
           (of_deflection ? of_deflection->integral(0.0, delta) : 0.5 * k * delta * delta);
  }
};

SpringLaw make_law(const std::string& label, const SpringDamperSpec& s) {
  if (!std::isfinite(s.stiffness) || s.stiffness < 0.0)
    throw ModelError("spring-damper '" + label + "': stiffness must be finite and >= 0");
  if (!std::isfinite(s.damping) || s.damping < 0.0)
    throw ModelError("spring-damper '" + label + "': damping must be finite and >= 0");
  if (!std::isfinite(s.preload))
    throw ModelError("spring-damper '" + label + "': preload must be finite");
  if (s.force_of_deflection)
    s.force_of_deflection->validate("spring-damper '" + label + "' force_of_deflection");
  if (s.force_of_rate) s.force_of_rate->validate("spring-damper '" + label + "' force_of_rate");
  return SpringLaw{s.stiffness, s.damping, s.preload, s.force_of_deflection, s.force_of_rate};
}

// Points a and p, d = p - a, L = |d|, n = d / L. Tension f(L - L0, Ldot) acts on p as -f n
// and on a as +f n, i.e. Q = -f J^T n (virtual work -f dL, dL = n^T J dq). With
// P = I - n n^T and Ldot = n . ddot:
//   K = -dQ/dq = J^T [ n (f_delta n^T + f_rate ddot^T P / L) + f P / L ] J
//   C = -dQ/dqd = J^T [ f_rate n n^T ] J
class SpringDamper final : public Force {
 public:
  SpringDamper(LocalExpr d, double free_length, SpringLaw law)
      : d_(std::move(d)), free_length_(free_length), law_(std::move(law)) {}

  void evaluate(const EvalContext& x, double* Q, double* K, double* C) const override {
    const Vec3 d = d_.value(x.q), dd = d_.rate(x.qd);
    const double L = d.norm();
    if (!(L > kMinLength)) return;  // no direction: no force (only off any physical path)
    const Vec3 n = d / L;
    const double delta = L - free_length_, rate = n.dot(dd);
    const double f = law_.elastic(delta) + law_.viscous(rate);
    add_jt(d_, -f * n, Q);
    const double kd = law_.elastic_slope(delta), cr = law_.viscous_slope(rate);
    if (K) {
      const Mat3 P = Mat3::Identity() - n * n.transpose();
      const Mat3 A = n * (kd * n.transpose() + (cr / L) * dd.transpose() * P) + (f / L) * P;
      add_jt_a_j(d_, A, cols(), K);
    }
    if (C) add_jt_a_j(d_, cr * n * n.transpose(), cols(), C);
  }

  double potential_energy(const EvalContext& x) const override {
    return law_.energy(d_.value(x.q).norm() - free_length_);
  }

  double dissipated_power(const EvalContext& x) const override {
    const Vec3 d = d_.value(x.q);
    const double L = d.norm();
    if (!(L > kMinLength)) return 0.0;
    const double rate = d.dot(d_.rate(x.qd)) / L;
    return law_.viscous(rate) * rate;
  }

  // The spring's length, its deflection from the free length (a suspension's travel from
  // its design position when the free length is the initial one; positive extended), the
  // deflection's rate and the tension.
  std::vector<Quantity> quantities() const override {
    return {{"length", "m"}, {"deflection", "m"}, {"rate", "m/s"}, {"force", "N"}};
  }
  void report(const EvalContext& x, double* out) const override {
    const Vec3 d = d_.value(x.q);
    const double L = d.norm();
    const double rate = L > kMinLength ? d.dot(d_.rate(x.qd)) / L : 0.0;
    out[0] = L;
    out[1] = L - free_length_;
    out[2] = rate;
    out[3] = L > kMinLength ? law_.elastic(out[1]) + law_.viscous(rate) : 0.0;
  }

 private:
  static constexpr double kMinLength = 1e-12;  // m
  LocalExpr d_;
  double free_length_;
  SpringLaw law_;
};

// Q = -f(q - q_free, qd), K = f_delta, C = f_rate (one column).
class CoordinateSpringDamper final : public Force {
 public:
  CoordinateSpringDamper(int coord, double free_value, SpringLaw law, bool angular)
      : coord_(coord), free_value_(free_value), law_(std::move(law)), angular_(angular) {}

  void evaluate(const EvalContext& x, double* Q, double* K, double* C) const override {
    const double delta = x.q[coord_] - free_value_, rate = x.qd[coord_];
    Q[0] -= law_.elastic(delta) + law_.viscous(rate);
    if (K) K[0] += law_.elastic_slope(delta);
    if (C) C[0] += law_.viscous_slope(rate);
  }
  double potential_energy(const EvalContext& x) const override {
    return law_.energy(x.q[coord_] - free_value_);
  }
  double dissipated_power(const EvalContext& x) const override {
    const double rate = x.qd[coord_];
    return law_.viscous(rate) * rate;
  }
  // The coordinate's deflection from the free value (a strut's travel from its design
  // length when the free length is the initial one; positive extended), its rate and the
  // force (torque on an angle), positive opposing a positive deflection.
  std::vector<Quantity> quantities() const override {
    if (angular_) return {{"deflection", "rad"}, {"rate", "rad/s"}, {"force", "N*m"}};
    return {{"deflection", "m"}, {"rate", "m/s"}, {"force", "N"}};
  }
  void report(const EvalContext& x, double* out) const override {
    out[0] = x.q[coord_] - free_value_;
    out[1] = x.qd[coord_];
    out[2] = law_.elastic(out[0]) + law_.viscous(out[1]);
  }

 private:
  int coord_;
  double free_value_;
  SpringLaw law_;
  bool angular_;
};

// u = d - d0 with d = p - a: Q = J^T (-diag(k) u - diag(c) udot), K = J^T diag(k) J,
// C = J^T diag(c) J, energy 1/2 u^T diag(k) u.
class Bushing final : public Force {
 public:
  Bushing(LocalExpr d, const Vec3& d0, const BushingSpec& s)
      : d_(std::move(d)), d0_(d0), k_(s.stiffness), c_(s.damping) {}

  void evaluate(const EvalContext& x, double* Q, double* K, double* C) const override {
    const Vec3 u = d_.value(x.q) - d0_, ud = d_.rate(x.qd);
    add_jt(d_, -(k_.cwiseProduct(u) + c_.cwiseProduct(ud)), Q);
    if (K) add_jt_a_j(d_, k_.asDiagonal().toDenseMatrix(), cols(), K);
    if (C) add_jt_a_j(d_, c_.asDiagonal().toDenseMatrix(), cols(), C);
  }
  double potential_energy(const EvalContext& x) const override {
    const Vec3 u = d_.value(x.q) - d0_;
    return 0.5 * u.dot(k_.cwiseProduct(u));
  }
  double dissipated_power(const EvalContext& x) const override {
    const Vec3 ud = d_.rate(x.qd);
    return ud.dot(c_.cwiseProduct(ud));
  }

 private:
  LocalExpr d_;
  Vec3 d0_, k_, c_;
};

}  // namespace

void add_spring_damper(ModelBuilder& b, const std::string& label, const VecExpr& a,
                       const VecExpr& p, const SpringDamperSpec& s) {
  SpringLaw law = make_law(label, s);
  const VecExpr d = VecExpr::diff(p, a);
  const double L0 = initial_value(b, d).norm();
  if (!(L0 > 1e-9))
    throw ModelError("spring-damper '" + label + "': the two points coincide initially");
  const double free_length = std::isnan(s.free_length) ? L0 : s.free_length;
  if (!std::isfinite(free_length) || free_length < 0.0)
    throw ModelError("spring-damper '" + label + "': free_length must be finite and >= 0");
  ColumnMap cols;
  LocalExpr e = b.compile(d, cols);
  auto f = std::make_unique<SpringDamper>(std::move(e), free_length, std::move(law));
  f->set_dofs(cols.dofs());
  f->set_label(label);
  b.add_force(std::move(f));
}

void add_coordinate_spring_damper(ModelBuilder& b, const std::string& label, CoordId c,
                                  const SpringDamperSpec& s) {
  SpringLaw law = make_law(label, s);
  // NaN free length: the coordinate's initial value (the spring starts relaxed).
  const double free_value = std::isnan(s.free_length) ? b.initial_value(c) : s.free_length;
  if (!std::isfinite(free_value))
    throw ModelError("spring-damper '" + label + "': free_length must be finite");
  ColumnMap cols;
  b.compile_coord(c, cols);
  auto f = std::make_unique<CoordinateSpringDamper>(cols.dofs().at(0), free_value, std::move(law),
                                                    b.coord_kind(c) == CoordinateKind::angle);
  f->set_dofs(cols.dofs());
  f->set_label(label);
  b.add_force(std::move(f));
}

void add_bushing(ModelBuilder& b, const std::string& label, const VecExpr& a,
                 const VecExpr& p, const BushingSpec& s) {
  if (!s.stiffness.allFinite() || (s.stiffness.array() < 0.0).any() ||
      !s.damping.allFinite() || (s.damping.array() < 0.0).any())
    throw ModelError("bushing '" + label + "': stiffness and damping must be finite and >= 0");
  const VecExpr d = VecExpr::diff(p, a);
  ColumnMap cols;
  LocalExpr e = b.compile(d, cols);
  auto f = std::make_unique<Bushing>(std::move(e), initial_value(b, d), s);
  f->set_dofs(cols.dofs());
  f->set_label(label);
  b.add_force(std::move(f));
}

}  // namespace twin::mbs
