#include "twin/observer/error_ekf.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace twin::observer {

ErrorEkf::ErrorEkf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o)
    : Filter(std::move(model), sensors, o) {}

void ErrorEkf::propagate(double h) {
  const mbs::StepReport rep = integ_->step(d_, h);
  if (!rep.converged) throw std::runtime_error(name() + " prediction: " + rep.message);
  ++counts_.steps;
  // F = [I, h I; 0, I]: P <- F P F^T + Q, blockwise.
  const Eigen::Index n = nz_;
  const Eigen::MatrixXd Pzv = P_.topRightCorner(n, n), Pvv = P_.bottomRightCorner(n, n);
  Eigen::MatrixXd nzz = P_.topLeftCorner(n, n) + h * (Pzv + Pzv.transpose()) + h * h * Pvv;
  const Eigen::MatrixXd nzv = Pzv + h * Pvv;
  P_.topLeftCorner(n, n) = 0.5 * (nzz + nzz.transpose());
  P_.topRightCorner(n, n) = nzv;
  P_.bottomLeftCorner(n, n) = nzv.transpose();
  add_plant_noise(h, P_);
}

void ErrorEkf::linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) {
  // In q-space first: y = h(q, qd) with gradients h_q, h_qd (Sensor::gradients); then
  // through the model: dq = R dz, dqd = R dzd + V dz, V = d(qd)/dz at fixed zd. So
  //   H = [h_q R + h_qd V,  h_qd R].
  // R comes with the velocity problem at the estimate; V, by central differences through
  // the position and velocity problems, only when a sensor reads velocities.
  const auto& z = integ_->independent();
  const Eigen::Index m = static_cast<Eigen::Index>(which.size()), n = model_->nq;
  H = Eigen::MatrixXd::Zero(m, 2 * nz_);
  yhat.resize(m);
  scratch_ = d_;
  if (!integ_->conform_to_independent(scratch_, &R_)) throw std::runtime_error(name() + ": the estimate does not assemble");
  bool velocities = false;
  for (int w : which) velocities = velocities || sensors_[static_cast<size_t>(w)].reads_velocities();
  if (velocities) {
    V_.resize(n, nz_);
    for (int k = 0; k < nz_; ++k) {
      const int i = z[static_cast<size_t>(k)];
      const double eps = 1e-6 * std::max(1.0, std::abs(d_.q[i]));
      for (int s = 0; s < 2; ++s) {
        scratch_ = d_;
        scratch_.q[i] += s == 0 ? eps : -eps;
        if (!integ_->conform_to_independent(scratch_, nullptr))
          throw std::runtime_error(name() + ": the estimate does not assemble next to itself (singular position?)");
        if (s == 0)
          V_.col(k) = scratch_.qd;
        else
          V_.col(k) = (V_.col(k) - scratch_.qd) / (2.0 * eps);
      }
    }
  }
  hq_.resize(n);
  hqd_.resize(n);
  hqdd_.resize(n);
  for (Eigen::Index a = 0; a < m; ++a) {
    const Sensor& s = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])];
    yhat[a] = s.measure(d_);
    s.gradients(d_, hq_.data(), hqd_.data(), hqdd_.data());
    H.row(a).head(nz_) = hq_.transpose() * R_;
    if (s.reads_velocities()) {
      H.row(a).head(nz_) += hqd_.transpose() * V_;
      H.row(a).tail(nz_) = hqd_.transpose() * R_;
    }
  }
}

}  // namespace twin::observer
