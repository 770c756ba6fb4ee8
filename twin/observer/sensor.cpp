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
  throw std::invalid_argument("unknown sensor kind '" + s + "' (expected encoder, gyroscope, accelerometer or position)");
}

std::string to_string(SensorKind k) {
  switch (k) {
    case SensorKind::encoder: return "encoder";
    case SensorKind::gyroscope: return "gyroscope";
    case SensorKind::accelerometer: return "accelerometer";
    case SensorKind::position: return "position";
  }
  return "?";
}

namespace {

void add_support(const mbs::LocalExpr& e, int dim, std::vector<int>& out) {
  for (const auto& t : e.terms)
    for (int k = 0; k < dim; ++k) out.push_back(t.coord + k);
}

}  // namespace

Sensor::Sensor(const mbs::Model& m, const SensorSpec& spec) : m_(&m), spec_(spec) {
  const std::string who = "sensor '" + spec.name + "' (" + to_string(spec.kind) + ")";
  if (!(spec.sigma > 0.0) || !std::isfinite(spec.sigma))
    throw std::invalid_argument(who + ": sigma must be positive and finite, got " + std::to_string(spec.sigma));
  if (!(spec.rate >= 0.0) || !std::isfinite(spec.rate))
    throw std::invalid_argument(who + ": rate must be >= 0 Hz (0: every filter step), got " + std::to_string(spec.rate));
  if (spec.kind == SensorKind::encoder) {
    coord_ = m.coordinate_index(spec.coordinate);
    if (coord_ < 0) throw std::invalid_argument(who + ": unknown coordinate '" + spec.coordinate + "' in " + m.where());
    support_ = {coord_};
  } else {
    for (const auto& b : m.bodies)
      if (b.name == spec.body) body_ = &b;
    if (!body_) throw std::invalid_argument(who + ": unknown body '" + spec.body + "' in " + m.where());
    const int axes = spec.kind == SensorKind::position ? m.dim : static_cast<int>(body_->basis.size());
    if (spec.axis < 0 || spec.axis >= axes || (spec.kind == SensorKind::gyroscope && m.dim == 2 && spec.axis != 0))
      throw std::invalid_argument(who + ": axis " + std::to_string(spec.axis) + " out of range (0 to " +
                                  std::to_string(axes - 1) + (m.dim == 2 ? "; planar gyroscopes read about z: 0" : "") + ")");
    if (m.dim == 3 && spec.kind == SensorKind::gyroscope && body_->basis.size() < 3)
      throw std::invalid_argument(who + ": body '" + spec.body + "' has no full frame (a spatial gyroscope needs three basis vectors)");
    add_support(body_->origin, m.dim, support_);
    for (const auto& e : body_->basis) add_support(e, m.dim, support_);
    std::sort(support_.begin(), support_.end());
    support_.erase(std::unique(support_.begin(), support_.end()), support_.end());
  }
  gravity_ = spec.gravity.allFinite() ? spec.gravity : m.gravity;
  xq_ = xqd_ = xqdd_ = Eigen::VectorXd::Zero(m.nq);
}

double Sensor::h(const double* q, const double* qd, const double* qdd) const {
  const mbs::Model& m = *m_;
  switch (spec_.kind) {
    case SensorKind::encoder: return q[coord_];
    case SensorKind::gyroscope: {
      if (m.dim == 2) {
        // Planar: the body's first basis vector u turns at (u x ud)_z / |u|^2.
        const mbs::Vec3 u = body_->basis[0].value(q), ud = body_->basis[0].rate(qd);
        return (u.x() * ud.y() - u.y() * ud.x()) / u.squaredNorm();
      }
      // Spatial: Ud = [w]x U for any rigid frame U (orthonormal or not): [w]x = Ud U^-1.
      mbs::Mat3 U, Ud;
      for (int k = 0; k < 3; ++k) {
        U.col(k) = body_->basis[static_cast<size_t>(k)].value(q);
        Ud.col(k) = body_->basis[static_cast<size_t>(k)].rate(qd);
      }
      const mbs::Mat3 A = Ud * U.inverse();
      const mbs::Vec3 w(0.5 * (A(2, 1) - A(1, 2)), 0.5 * (A(0, 2) - A(2, 0)), 0.5 * (A(1, 0) - A(0, 1)));
      return w.dot(U.col(spec_.axis).normalized());
    }
    case SensorKind::accelerometer: {
      mbs::Vec3 a = body_->origin.rate(qdd);
      for (size_t k = 0; k < body_->basis.size() && k < 3; ++k) a += spec_.at[static_cast<Eigen::Index>(k)] * body_->basis[k].rate(qdd);
      const mbs::Vec3 axis = body_->basis[static_cast<size_t>(spec_.axis)].value(q).normalized();
      return (a - gravity_).dot(axis);
    }
    case SensorKind::position: {
      mbs::Vec3 p = body_->origin.value(q);
      for (size_t k = 0; k < body_->basis.size() && k < 3; ++k) p += spec_.at[static_cast<Eigen::Index>(k)] * body_->basis[k].value(q);
      return p[spec_.axis];
    }
  }
  return 0.0;
}

void Sensor::gradients(const mbs::Data& d, double* hq, double* hqd, double* hqdd) const {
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
  diff(xq_, hq);
  if (reads_velocities()) diff(xqd_, hqd);
  if (reads_accelerations()) diff(xqdd_, hqdd);
}

}  // namespace twin::observer
