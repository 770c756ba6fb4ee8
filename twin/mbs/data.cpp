#include "twin/mbs/data.hpp"

#include <algorithm>
#include <cmath>

namespace twin::mbs {

Data::Data(const Model& m)
    : q(m.q0), qd(m.qd0), qdd(Eigen::VectorXd::Zero(m.nq)), lambda(Eigen::VectorXd::Zero(m.nc)),
      input_value(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(m.inputs.size()))),
      input_rate(input_value), input_accel(input_value),
      force_state(Eigen::VectorXd::Zero(m.force_state_size)) {
  for (const auto& f : m.forces)
    if (f->state_size() > 0) f->initial_state(q.data(), force_state.data() + f->state_offset());
}

EvalContext context_of(const Data& d) {
  EvalContext x;
  x.t = d.t;
  x.q = d.q.data();
  x.qd = d.qd.data();
  if (d.qdd.size()) x.qdd = d.qdd.data();
  if (d.force_state.size()) x.force_state = d.force_state.data();
  if (d.applied_force.size() == d.q.size()) x.applied_force = d.applied_force.data();
  if (d.input_value.size()) {
    x.input_value = d.input_value.data();
    x.input_rate = d.input_rate.data();
    x.input_accel = d.input_accel.data();
  }
  return x;
}

double kinetic_energy(const Model& m, const Data& d) {
  double t = 0.0;
  for (const auto& b : m.mass) {
    const int k = static_cast<int>(b.dofs.size());
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < k; ++j) t += d.qd[b.dofs[i]] * b.M(i, j) * d.qd[b.dofs[j]];
  }
  t *= 0.5;
  const EvalContext x = context_of(d);
  for (const auto& f : m.forces)
    if (f->inertial()) t += f->kinetic_energy(x);
  return t;
}

double potential_energy(const Model& m, const Data& d) {
  // Gravity: Q_g is constant and material points are linear in q, so V = -Q_g . q
  // (up to a constant from the fixed points).
  double v = -m.gravity_force.dot(d.q);
  const EvalContext x = context_of(d);
  for (const auto& f : m.forces) v += f->potential_energy(x);
  return v;
}

ConstraintViolation constraint_violation(const Model& m, const Data& d) {
  ConstraintViolation out;
  const EvalContext x = context_of(d);
  std::vector<double> phi, jac, pt, ptt;
  for (const auto& c : m.constraints) {
    const int r = c->rows(), n = c->cols();
    phi.assign(static_cast<size_t>(r), 0.0);
    jac.assign(static_cast<size_t>(r) * n, 0.0);
    pt.assign(static_cast<size_t>(r), 0.0);
    ptt.assign(static_cast<size_t>(r), 0.0);
    c->evaluate(x, phi.data(), jac.data());
    if (c->time_dependent()) c->time_derivatives(x, pt.data(), ptt.data());
    for (int i = 0; i < r; ++i) {
      out.position = std::max(out.position, std::abs(phi[i]));
      double v = pt[i];
      for (int k = 0; k < n; ++k) v += jac[i * n + k] * d.qd[c->dofs()[k]];
      out.velocity = std::max(out.velocity, std::abs(v));
    }
  }
  return out;
}

int output_size(const Model& m) {
  int n = 0;
  for (const auto& o : m.outputs) n += o.kind == OutputInfo::Kind::point ? m.dim : 1;
  return n;
}

void evaluate_outputs(const Model& m, const Data& d, double* out) {
  for (const auto& o : m.outputs) {
    // A point is linear in q with constant coefficients, so its velocity and acceleration
    // are the same expression over qd and qdd (without the constant).
    const Eigen::VectorXd& x = o.derivative == 0 ? d.q : o.derivative == 1 ? d.qd : d.qdd;
    if (o.kind == OutputInfo::Kind::point) {
      const Vec3 p = o.derivative == 0 ? o.expr.value(x.data()) : o.expr.rate(x.data());
      for (int k = 0; k < m.dim; ++k) *out++ = p[k];
    } else {
      *out++ = x[o.coord];
    }
  }
}

std::vector<std::string> output_names(const Model& m) {
  std::vector<std::string> names;
  static const char* axes[] = {".x", ".y", ".z"};
  for (const auto& o : m.outputs) {
    if (o.kind == OutputInfo::Kind::point)
      for (int k = 0; k < m.dim; ++k) names.push_back(o.name + axes[k]);
    else
      names.push_back(o.name);
  }
  return names;
}

std::string coordinate_unit(CoordinateKind kind, int derivative) {
  static const char* suffix[] = {"", "/s", "/s^2"};
  const char* rate = suffix[derivative < 0 || derivative > 2 ? 0 : derivative];
  switch (kind) {
    case CoordinateKind::point:
    case CoordinateKind::distance: return std::string("m") + rate;
    case CoordinateKind::angle: return std::string("rad") + rate;
    case CoordinateKind::vector: return derivative == 0 ? "1" : std::string("1") + rate;
  }
  return "";
}

std::vector<std::string> output_units(const Model& m) {
  std::vector<std::string> units;
  for (const auto& o : m.outputs) {
    if (o.kind == OutputInfo::Kind::point)
      units.insert(units.end(), static_cast<std::size_t>(m.dim), coordinate_unit(CoordinateKind::point, o.derivative));
    else
      units.push_back(o.coord >= 0 && o.coord < m.nq ? coordinate_unit(m.coords[static_cast<std::size_t>(o.coord)].kind, o.derivative) : "");
  }
  return units;
}

std::vector<int> output_derivatives(const Model& m) {
  std::vector<int> d;
  for (const auto& o : m.outputs) d.insert(d.end(), o.kind == OutputInfo::Kind::point ? static_cast<std::size_t>(m.dim) : 1u, o.derivative);
  return d;
}

}  // namespace twin::mbs
