#include "twin/observer/sensor.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace twin::observer {

SensorKind parse_sensor_kind(const std::string& s) {
  if (s == "encoder") return SensorKind::encoder;
  if (s == "gyroscope" || s == "gyro") return SensorKind::gyroscope;
  if (s == "accelerometer") return SensorKind::accelerometer;
  if (s == "position") return SensorKind::position;
  if (s == "wheel_speed") return SensorKind::wheel_speed;
  if (s == "odometer") return SensorKind::odometer;
  if (s == "distance") return SensorKind::distance;
  throw std::invalid_argument("unknown sensor kind '" + s + "' (expected encoder, gyroscope, accelerometer, position, wheel_speed, distance or odometer)");
}

std::string to_string(SensorKind k) {
  switch (k) {
    case SensorKind::encoder: return "encoder";
    case SensorKind::gyroscope: return "gyroscope";
    case SensorKind::accelerometer: return "accelerometer";
    case SensorKind::position: return "position";
    case SensorKind::wheel_speed: return "wheel_speed";
    case SensorKind::odometer: return "odometer";
    case SensorKind::distance: return "distance";
  }
  return "?";
}

namespace {

void add_support(const mbs::LocalExpr& e, int dim, std::vector<int>& out) {
  for (const auto& t : e.terms)
    for (int k = 0; k < dim; ++k) out.push_back(t.coord + k);
}

void add_support(const mbs::BodyInfo& b, int dim, std::vector<int>& out) {
  add_support(b.origin, dim, out);
  for (const auto& e : b.basis) add_support(e, dim, out);
}

// A point of a body at local coordinates `at` on its frame (origin + at_k basis_k).
mbs::Vec3 body_point(const mbs::BodyInfo& b, const mbs::Vec3& at, const double* q) {
  mbs::Vec3 p = b.origin.value(q);
  for (size_t k = 0; k < b.basis.size() && k < 3; ++k) p += at[static_cast<Eigen::Index>(k)] * b.basis[k].value(q);
  return p;
}

// Planar angular rate of a body: its first basis vector u turns at (u x ud)_z / |u|^2.
double planar_rate(const mbs::BodyInfo& b, const double* q, const double* qd) {
  const mbs::Vec3 u = b.basis[0].value(q), ud = b.basis[0].rate(qd);
  return (u.x() * ud.y() - u.y() * ud.x()) / u.squaredNorm();
}

}  // namespace

mbs::Vec3 angular_velocity(const mbs::BodyInfo& b, const double* q, const double* qd, mbs::Mat3* frame) {
  // Ud = [w]x U for any rigid frame U (orthonormal or not): [w]x = Ud U^-1.
  mbs::Mat3 U, Ud;
  for (int k = 0; k < 3; ++k) {
    U.col(k) = b.basis[static_cast<size_t>(k)].value(q);
    Ud.col(k) = b.basis[static_cast<size_t>(k)].rate(qd);
  }
  const mbs::Mat3 A = Ud * U.inverse();
  if (frame) *frame = U;
  return {0.5 * (A(2, 1) - A(1, 2)), 0.5 * (A(0, 2) - A(2, 0)), 0.5 * (A(1, 0) - A(0, 1))};
}

Sensor::Sensor(const mbs::Model& m, const SensorSpec& spec) : m_(&m), spec_(spec) {
  const std::string who = "sensor '" + spec.name + "' (" + to_string(spec.kind) + ")";
  if (!(spec.sigma > 0.0) || !std::isfinite(spec.sigma))
    throw std::invalid_argument(who + ": sigma must be positive and finite, got " + std::to_string(spec.sigma));
  if (!(spec.model_sigma >= 0.0) || !std::isfinite(spec.model_sigma))
    throw std::invalid_argument(who + ": model_sigma must be >= 0 and finite, got " + std::to_string(spec.model_sigma));
  if (!(spec.rate >= 0.0) || !std::isfinite(spec.rate))
    throw std::invalid_argument(who + ": rate must be >= 0 Hz (0: every filter step), got " + std::to_string(spec.rate));
  auto find_body = [&](const std::string& name, const char* field) -> const mbs::BodyInfo* {
    for (const auto& b : m.bodies)
      if (b.name == name) return &b;
    throw std::invalid_argument(who + ": unknown body '" + name + "' (field '" + field + "') in " + m.where());
  };
  if (spec.kind == SensorKind::odometer) {
    if (spec.coordinates.empty()) throw std::invalid_argument(who + ": needs 'coordinates' (the driven wheels' spin coordinates)");
    if (!(spec.radius > 0.0) || !std::isfinite(spec.radius))
      throw std::invalid_argument(who + ": 'radius' must be a positive rolling radius in m, got " + std::to_string(spec.radius));
    for (const auto& c : spec.coordinates) {
      const int i = m.coordinate_index(c);
      if (i < 0) throw std::invalid_argument(who + ": unknown coordinate '" + c + "' in " + m.where());
      support_.push_back(i);
    }
    std::sort(support_.begin(), support_.end());
    if (std::adjacent_find(support_.begin(), support_.end()) != support_.end())
      throw std::invalid_argument(who + ": a coordinate appears twice in 'coordinates'");
  } else if (spec.kind == SensorKind::encoder || (spec.kind == SensorKind::wheel_speed && !spec.coordinate.empty())) {
    coord_ = m.coordinate_index(spec.coordinate);
    if (coord_ < 0) throw std::invalid_argument(who + ": unknown coordinate '" + spec.coordinate + "' in " + m.where());
    support_ = {coord_};
  } else {
    if (spec.body.empty())
      throw std::invalid_argument(who + ": needs 'body'" + (spec.kind == SensorKind::wheel_speed ? " (or 'coordinate': a rotor's spin)" : ""));
    body_ = find_body(spec.body, "body");
    const int axes = spec.kind == SensorKind::position ? m.dim : static_cast<int>(body_->basis.size());
    if (spec.kind == SensorKind::gyroscope || spec.kind == SensorKind::accelerometer || spec.kind == SensorKind::position)
      if (spec.axis < 0 || spec.axis >= axes || (spec.kind == SensorKind::gyroscope && m.dim == 2 && spec.axis != 0))
        throw std::invalid_argument(who + ": axis " + std::to_string(spec.axis) + " out of range (0 to " +
                                    std::to_string(axes - 1) + (m.dim == 2 ? "; planar gyroscopes read about z: 0" : "") + ")");
    if (m.dim == 3 && spec.kind == SensorKind::gyroscope && body_->basis.size() < 3)
      throw std::invalid_argument(who + ": body '" + spec.body + "' has no full frame (a spatial gyroscope needs three basis vectors)");
    if (spec.kind == SensorKind::wheel_speed) {
      if (m.dim != 2)
        throw std::invalid_argument(who + ": a spatial wheel speed reads the rotor's spin coordinate: give 'coordinate' instead of 'body'");
      if (body_->basis.empty()) throw std::invalid_argument(who + ": body '" + spec.body + "' has no basis vector to turn");
    }
    if (!spec.relative_to.empty()) {
      other_ = find_body(spec.relative_to, "relative_to");
      if (spec.kind == SensorKind::wheel_speed && other_->basis.empty())
        throw std::invalid_argument(who + ": body '" + spec.relative_to + "' has no basis vector to turn");
      add_support(*other_, m.dim, support_);
    }
    add_support(*body_, m.dim, support_);
    std::sort(support_.begin(), support_.end());
    support_.erase(std::unique(support_.begin(), support_.end()), support_.end());
  }
  at_ = spec.at;
  if (body_ && spec.axis >= 0 && spec.axis < 3) axis_[spec.axis] = 1.0;
  // Reference-configuration world coordinates -> a body's local coefficients.
  const Eigen::Index n = m.dim;
  auto local = [&](const mbs::BodyInfo& b, const mbs::Vec3& w, bool is_point) {
    if (static_cast<Eigen::Index>(b.basis.size()) < n)
      throw std::invalid_argument(who + ": body '" + b.name + "' has no full frame; give 'at' and 'axis' in its basis vectors");
    const Eigen::MatrixXd X = b.basis_ref.topLeftCorner(n, n);
    mbs::Vec3 c = mbs::Vec3::Zero();
    c.head(n) = Eigen::FullPivLU<Eigen::MatrixXd>(X).solve((is_point ? mbs::Vec3(w - b.origin_ref) : w).head(n));
    return c;
  };
  if (body_ && spec.site.head(n).allFinite()) at_ = local(*body_, spec.site, true);
  if (body_ && spec.direction.head(n).allFinite()) {
    if (!(spec.direction.head(n).norm() > 0.0)) throw std::invalid_argument(who + ": 'direction' must not be zero");
    axis_ = local(*body_, spec.direction, false);
  }
  if (spec.kind == SensorKind::distance) to_ = other_ ? local(*other_, spec.to, true) : spec.to;
  gravity_ = spec.gravity.allFinite() ? spec.gravity : m.gravity;
  xq_ = xqd_ = xqdd_ = Eigen::VectorXd::Zero(m.nq);
}

double Sensor::h(const double* q, const double* qd, const double* qdd) const {
  const mbs::Model& m = *m_;
  switch (spec_.kind) {
    case SensorKind::encoder: return q[coord_];
    case SensorKind::gyroscope: {
      if (m.dim == 2) return planar_rate(*body_, q, qd);
      mbs::Mat3 U;
      const mbs::Vec3 w = angular_velocity(*body_, q, qd, &U);
      return w.dot((U * axis_).normalized());
    }
    case SensorKind::accelerometer: {
      mbs::Vec3 a = body_->origin.rate(qdd);
      mbs::Vec3 axis = mbs::Vec3::Zero();
      for (size_t k = 0; k < body_->basis.size() && k < 3; ++k) {
        a += at_[static_cast<Eigen::Index>(k)] * body_->basis[k].rate(qdd);
        axis += axis_[static_cast<Eigen::Index>(k)] * body_->basis[k].value(q);
      }
      axis.normalize();
      return (a - gravity_).dot(axis);
    }
    case SensorKind::position: return body_point(*body_, at_, q)[spec_.axis];
    case SensorKind::wheel_speed:
      if (coord_ >= 0) return qd[coord_];
      return planar_rate(*body_, q, qd) - (other_ ? planar_rate(*other_, q, qd) : 0.0);
    case SensorKind::distance:
      return (body_point(*body_, at_, q) - (other_ ? body_point(*other_, to_, q) : to_)).norm();
    case SensorKind::odometer: {
      double sum = 0.0;
      for (int i : support_) sum += qd[i];
      return spec_.radius * sum / static_cast<double>(support_.size());
    }
  }
  return 0.0;
}

namespace {

mbs::Mat3 skew(const mbs::Vec3& x) {
  mbs::Mat3 S;
  S << 0.0, -x.z(), x.y(), x.z(), 0.0, -x.x(), -x.y(), x.x(), 0.0;
  return S;
}

// d(planar rate)/du and /dud: h = (u x ud)_z / |u|^2.
void planar_rate_gradients(const mbs::BodyInfo& b, const double* q, const double* qd, double sign, double* hq, double* hqd) {
  const mbs::Vec3 u = b.basis[0].value(q), ud = b.basis[0].rate(qd);
  const double u2 = u.squaredNorm(), h = (u.x() * ud.y() - u.y() * ud.x()) / u2;
  b.basis[0].add_gradient(sign * (mbs::Vec3(ud.y(), -ud.x(), 0.0) - 2.0 * h * u) / u2, hq);
  b.basis[0].add_gradient(sign * mbs::Vec3(-u.y(), u.x(), 0.0) / u2, hqd);
}

// d(p . w)/dq of a body's point p = origin + at_k basis_k, into g.
void point_gradient(const mbs::BodyInfo& b, const mbs::Vec3& at, const mbs::Vec3& w, double* g) {
  b.origin.add_gradient(w, g);
  for (size_t k = 0; k < b.basis.size() && k < 3; ++k) b.basis[k].add_gradient(at[static_cast<Eigen::Index>(k)] * w, g);
}

}  // namespace

void Sensor::gradients(const mbs::Data& d, double* hq, double* hqd, double* hqdd) const {
  // In closed form: a body's points and basis vectors are linear in q (natural coordinates),
  // so each reading's gradient is a few 3-vectors pushed through them (LocalExpr::
  // add_gradient). numeric_gradients() is the central-difference check (the tests).
  const int n = m_->nq;
  std::fill_n(hq, n, 0.0);
  std::fill_n(hqd, n, 0.0);
  std::fill_n(hqdd, n, 0.0);
  const double *q = d.q.data(), *qd = d.qd.data(), *qdd = d.qdd.data();
  switch (spec_.kind) {
    case SensorKind::encoder: hq[coord_] = 1.0; return;
    case SensorKind::gyroscope: {
      if (m_->dim == 2) {
        planar_rate_gradients(*body_, q, qd, 1.0, hq, hqd);
        return;
      }
      // h = w . m/|m|, m = U a, w = vee(skew(Ud U^-1)) = 1/2 sum_k v_k x ud_k (v_k: row k
      // of V = U^-1): dh/dud_k = 1/2 mh x v_k; and dh/dU = 1/2 (V [mh]x Ud V)^T + p a^T,
      // p = (I - mh mh^T) w / |m| (the axis turning with the body).
      mbs::Mat3 U, Ud;
      for (int k = 0; k < 3; ++k) {
        U.col(k) = body_->basis[static_cast<size_t>(k)].value(q);
        Ud.col(k) = body_->basis[static_cast<size_t>(k)].rate(qd);
      }
      const mbs::Mat3 V = U.inverse(), A = Ud * V;
      const mbs::Vec3 w(0.5 * (A(2, 1) - A(1, 2)), 0.5 * (A(0, 2) - A(2, 0)), 0.5 * (A(1, 0) - A(0, 1)));
      const mbs::Vec3 m = U * axis_;
      const double mn = m.norm();
      const mbs::Vec3 mh = m / mn, p = (w - mh * mh.dot(w)) / mn;
      const mbs::Mat3 G = 0.5 * (V * skew(mh) * Ud * V).transpose() + p * axis_.transpose();
      for (int k = 0; k < 3; ++k) {
        const auto& e = body_->basis[static_cast<size_t>(k)];
        e.add_gradient(0.5 * mh.cross(mbs::Vec3(V.row(k).transpose())), hqd);
        e.add_gradient(G.col(k), hq);
      }
      return;
    }
    case SensorKind::accelerometer: {
      // h = (a - g) . nh, a = origin'' + at_k basis_k'' (linear in qdd), nh = n/|n|,
      // n = axis_k basis_k (linear in q).
      mbs::Vec3 a = body_->origin.rate(qdd), axis = mbs::Vec3::Zero();
      for (size_t k = 0; k < body_->basis.size() && k < 3; ++k) {
        a += at_[static_cast<Eigen::Index>(k)] * body_->basis[k].rate(qdd);
        axis += axis_[static_cast<Eigen::Index>(k)] * body_->basis[k].value(q);
      }
      const double an = axis.norm();
      const mbs::Vec3 nh = axis / an, f = a - gravity_;
      point_gradient(*body_, at_, nh, hqdd);
      const mbs::Vec3 p = (f - nh * nh.dot(f)) / an;
      for (size_t k = 0; k < body_->basis.size() && k < 3; ++k) body_->basis[k].add_gradient(axis_[static_cast<Eigen::Index>(k)] * p, hq);
      return;
    }
    case SensorKind::position: point_gradient(*body_, at_, mbs::Vec3::Unit(spec_.axis), hq); return;
    case SensorKind::wheel_speed:
      if (coord_ >= 0) {
        hqd[coord_] = 1.0;
        return;
      }
      planar_rate_gradients(*body_, q, qd, 1.0, hq, hqd);
      if (other_) planar_rate_gradients(*other_, q, qd, -1.0, hq, hqd);
      return;
    case SensorKind::distance: {
      const mbs::Vec3 r = body_point(*body_, at_, q) - (other_ ? body_point(*other_, to_, q) : to_);
      const mbs::Vec3 u = r / r.norm();
      point_gradient(*body_, at_, u, hq);
      if (other_) point_gradient(*other_, to_, -u, hq);
      return;
    }
    case SensorKind::odometer:
      for (int i : support_) hqd[i] = spec_.radius / static_cast<double>(support_.size());
      return;
  }
}

void Sensor::numeric_gradients(const mbs::Data& d, double* hq, double* hqd, double* hqdd) const {
  const int n = m_->nq;
  std::fill_n(hq, n, 0.0);
  std::fill_n(hqd, n, 0.0);
  std::fill_n(hqdd, n, 0.0);
  xq_ = d.q;
  xqd_ = d.qd;
  xqdd_ = d.qdd;
  // Central differences, step 1e-6 of the value's scale: truncation ~1e-12, round-off
  // ~1e-10 relative, well below any sensor's noise.
  auto diff = [&](Eigen::VectorXd& x, double* out) {
    for (int i : support_) {
      const double x0 = x[i], step = 1e-6 * std::max(1.0, std::abs(x0));
      x[i] = x0 + step;
      const double up = h(xq_.data(), xqd_.data(), xqdd_.data());
      x[i] = x0 - step;
      const double down = h(xq_.data(), xqd_.data(), xqdd_.data());
      x[i] = x0;
      out[i] = (up - down) / (2.0 * step);
    }
  };
  if (spec_.kind == SensorKind::encoder) {
    hq[coord_] = 1.0;
    return;
  }
  if (spec_.kind == SensorKind::wheel_speed && coord_ >= 0) {
    hqd[coord_] = 1.0;
    return;
  }
  diff(xq_, hq);
  if (reads_velocities()) diff(xqd_, hqd);
  if (reads_accelerations()) diff(xqdd_, hqdd);
}

}  // namespace twin::observer
