#include "twin/observer/chassis_states.hpp"

#include "twin/observer/sensor.hpp"

#include <cmath>
#include <stdexcept>

namespace twin::observer {

ChassisStates::ChassisStates(const mbs::Model& m, const std::string& body) : m_(&m) {
  for (const auto& b : m.bodies)
    if (b.name == body) body_ = &b;
  if (!body_) throw std::invalid_argument("chassis: unknown body '" + body + "' in " + m.where());
  if (m.dim == 3) {
    if (body_->basis.size() < 3)
      throw std::invalid_argument("chassis: body '" + body + "' has no full frame (three basis vectors) in " + m.where());
    names_ = {"forward_velocity", "lateral_velocity", "vertical_velocity", "roll_rate", "pitch_rate", "yaw_rate", "sideslip"};
    ref_inverse_ = body_->basis_ref.inverse();
    units_ = {"m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad"};
  } else {
    if (body_->basis.empty()) throw std::invalid_argument("chassis: body '" + body + "' has no basis vector in " + m.where());
    names_ = {"forward_velocity", "vertical_velocity", "pitch_rate"};
    units_ = {"m/s", "m/s", "rad/s"};
  }
}

std::vector<double> ChassisStates::read(const mbs::Data& d) const {
  const double* q = d.q.data();
  const double* qd = d.qd.data();
  const mbs::Vec3 v = body_->origin.rate(qd);
  if (m_->dim == 2) {
    const mbs::Vec3 u = body_->basis[0].value(q), ud = body_->basis[0].rate(qd);
    return {v.x(), v.y(), (u.x() * ud.y() - u.y() * ud.x()) / u.squaredNorm()};
  }
  mbs::Mat3 U;
  const mbs::Vec3 w = angular_velocity(*body_, q, qd, &U);
  std::vector<double> out(7);
  // The chassis axes are the world axes of the reference configuration, carried by the
  // body's rotation U X^-1 (X: its basis in the reference configuration; the basis may be
  // point differences, FL - O, before the unit vectors).
  const mbs::Mat3 A = U * ref_inverse_;
  for (int k = 0; k < 3; ++k) {
    const mbs::Vec3 e = A.col(k).normalized();
    out[static_cast<size_t>(k)] = v.dot(e);
    out[static_cast<size_t>(3 + k)] = w.dot(e);
  }
  out[6] = std::atan2(out[1], out[0]);
  return out;
}

}  // namespace twin::observer
