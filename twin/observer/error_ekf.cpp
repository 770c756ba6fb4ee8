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
  const auto& z = integ_->independent();
  const Eigen::Index m = static_cast<Eigen::Index>(which.size());
  H = Eigen::MatrixXd::Zero(m, 2 * nz_);
  yhat.resize(m);
  for (Eigen::Index a = 0; a < m; ++a) yhat[a] = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])].measure(d_);
  scratch_ = d_;
  if (!integ_->conform_to_independent(scratch_, &R_)) throw std::runtime_error(name() + ": the estimate does not assemble");
  Eigen::VectorXd up(m), down(m);
  auto measure_all = [&](Eigen::VectorXd& out) {
    for (Eigen::Index a = 0; a < m; ++a) out[a] = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])].measure(scratch_);
  };
  for (int k = 0; k < nz_; ++k) {
    const int i = z[static_cast<size_t>(k)];
    // Positions: central differences through the position and velocity problems (the
    // velocities move with z at fixed zd); the step 1e-6 leaves errors ~1e-12.
    const double eps = 1e-6 * std::max(1.0, std::abs(d_.q[i]));
    for (int s = 0; s < 2; ++s) {
      scratch_ = d_;
      scratch_.q[i] += s == 0 ? eps : -eps;
      if (!integ_->conform_to_independent(scratch_, nullptr))
        throw std::runtime_error(name() + ": the estimate does not assemble next to itself (singular position?)");
      measure_all(s == 0 ? up : down);
    }
    H.col(k) = (up - down) / (2.0 * eps);
    const double epsv = 1e-6 * std::max(1.0, std::abs(d_.qd[i]));
    for (int s = 0; s < 2; ++s) {
      scratch_ = d_;
      scratch_.qd += (s == 0 ? epsv : -epsv) * R_.col(k);
      measure_all(s == 0 ? up : down);
    }
    H.col(nz_ + k) = (up - down) / (2.0 * epsv);
  }
}

}  // namespace twin::observer
