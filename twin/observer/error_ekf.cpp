#include "twin/observer/error_ekf.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace twin::observer {

ErrorEkf::ErrorEkf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o)
    : model_(std::move(model)), options_(o) {
  if (o.integrator.formulation != mbs::Formulation::matrix_r)
    throw std::invalid_argument(model_->where() + ": the errorEKF runs on the matrix-R formulation (its state is the independent coordinates)");
  if (!(o.dt > 0.0)) throw std::invalid_argument("errorEKF: dt must be positive");
  if (!(o.acceleration_psd >= 0.0)) throw std::invalid_argument("errorEKF: acceleration_psd must be >= 0");
  for (const auto& s : sensors) {
    if (s.kind == SensorKind::accelerometer)
      throw std::invalid_argument("sensor '" + s.name + "': the errorEKF does not take accelerometers yet (their Jacobian needs the dynamics)");
    sensors_.emplace_back(*model_, s);
  }
  integ_ = mbs::make_integrator(model_, o.integrator);
}

void ErrorEkf::initialize(const mbs::Data& d0, const Eigen::VectorXd& sigma0) {
  d_ = d0;
  integ_->initialize(d_);
  nz_ = static_cast<int>(integ_->independent().size());
  if (sigma0.size() != 2 * nz_) {
    std::ostringstream os;
    os << "errorEKF: " << sigma0.size() << " initial standard deviations for " << 2 * nz_ << " states (z and zd of "
       << nz_ << " independent coordinates)";
    throw std::invalid_argument(os.str());
  }
  P_ = sigma0.array().square().matrix().asDiagonal();
  scratch_ = d_;
  counts_ = FilterCounts{};
  problem_.clear();
}

void ErrorEkf::propagate_covariance(double h) {
  // F = [I, h I; 0, I]: P <- F P F^T + Q, written blockwise.
  const Eigen::Index n = nz_;
  Eigen::MatrixXd Pzz = P_.topLeftCorner(n, n), Pzv = P_.topRightCorner(n, n), Pvv = P_.bottomRightCorner(n, n);
  const double q = options_.acceleration_psd;
  Eigen::MatrixXd nzz = Pzz + h * (Pzv + Pzv.transpose()) + h * h * Pvv;
  Eigen::MatrixXd nzv = Pzv + h * Pvv;
  nzz.diagonal().array() += q * h * h * h / 3.0;
  nzv.diagonal().array() += q * h * h / 2.0;
  Pvv.diagonal().array() += q * h;
  P_.topLeftCorner(n, n) = 0.5 * (nzz + nzz.transpose());
  P_.topRightCorner(n, n) = nzv;
  P_.bottomLeftCorner(n, n) = nzv.transpose();
  P_.bottomRightCorner(n, n) = Pvv;
}

void ErrorEkf::predict_to(double t) {
  // (A step that would end within 1 ns of t ends at t.)
  while (t - d_.t > 1e-9) {
    const double h = std::min(options_.dt, t - d_.t);
    const mbs::StepReport rep = integ_->step(d_, h);
    if (!rep.converged) throw std::runtime_error("errorEKF prediction: " + rep.message);
    ++counts_.steps;
    propagate_covariance(h);
  }
}

void ErrorEkf::measurement_jacobian(const std::vector<int>& which, Eigen::MatrixXd& H) {
  const auto& z = integ_->independent();
  const Eigen::Index m = static_cast<Eigen::Index>(which.size());
  H = Eigen::MatrixXd::Zero(m, 2 * nz_);
  scratch_ = d_;
  Eigen::MatrixXd R;
  if (!integ_->conform_to_independent(scratch_, &R)) throw std::runtime_error("errorEKF: the estimate does not assemble");
  std::vector<double> up(static_cast<size_t>(m)), down(static_cast<size_t>(m));
  auto measure_all = [&](std::vector<double>& out) {
    for (Eigen::Index a = 0; a < m; ++a) out[static_cast<size_t>(a)] = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])].measure(scratch_);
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
        throw std::runtime_error("errorEKF: the estimate does not assemble next to itself (singular position?)");
      measure_all(s == 0 ? up : down);
    }
    for (Eigen::Index a = 0; a < m; ++a) H(a, k) = (up[static_cast<size_t>(a)] - down[static_cast<size_t>(a)]) / (2.0 * eps);
    // Velocities: qd = R zd + s_v is linear in zd.
    const double epsv = 1e-6 * std::max(1.0, std::abs(d_.qd[i]));
    for (int s = 0; s < 2; ++s) {
      scratch_ = d_;
      scratch_.qd += (s == 0 ? epsv : -epsv) * R.col(k);
      measure_all(s == 0 ? up : down);
    }
    for (Eigen::Index a = 0; a < m; ++a) H(a, nz_ + k) = (up[static_cast<size_t>(a)] - down[static_cast<size_t>(a)]) / (2.0 * epsv);
  }
}

const UpdateOutcome& ErrorEkf::correct(const std::vector<Measurement>& ms) {
  last_ = UpdateOutcome{};
  std::vector<int> which;
  std::vector<double> values;
  for (const auto& me : ms) {
    if (me.sensor < 0 || me.sensor >= static_cast<int>(sensors_.size()))
      throw std::invalid_argument("errorEKF: measurement of sensor " + std::to_string(me.sensor) + ", which does not exist");
    if (!std::isfinite(me.value)) {
      ++counts_.not_finite;
      continue;
    }
    which.push_back(me.sensor);
    values.push_back(me.value);
  }
  if (which.empty()) return last_;
  const Eigen::Index m = static_cast<Eigen::Index>(which.size());
  Eigen::VectorXd nu(m), r(m);
  for (Eigen::Index a = 0; a < m; ++a) {
    const Sensor& s = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])];
    nu[a] = values[static_cast<size_t>(a)] - s.measure(d_);
    r[a] = s.sigma() * s.sigma();
  }
  Eigen::MatrixXd H;
  measurement_jacobian(which, H);
  Eigen::MatrixXd P = P_;
  Eigen::VectorXd dx;
  std::string why;
  if (!joseph_update(P, H, r, nu, options_.gate, dx, last_, &why)) {
    ++counts_.failed;
    problem_ = "t = " + std::to_string(d_.t) + " s: " + why;
    return last_;
  }
  counts_.gated += last_.gated;
  if (last_.used == 0) return last_;
  const auto& z = integ_->independent();
  scratch_ = d_;
  for (int k = 0; k < nz_; ++k) {
    d_.q[z[static_cast<size_t>(k)]] += dx[k];
    d_.qd[z[static_cast<size_t>(k)]] += dx[nz_ + k];
  }
  if (!integ_->conform_to_independent(d_, nullptr)) {
    d_ = scratch_;
    ++counts_.failed;
    problem_ = "t = " + std::to_string(d_.t) + " s: the corrected state does not assemble; correction refused";
    return last_;
  }
  P_ = P;
  ++counts_.updates;
  counts_.measurements += last_.used;
  if (!covariance_ok(P_, &why)) {
    ++counts_.covariance_bad;
    problem_ = "t = " + std::to_string(d_.t) + " s: " + why;
  }
  return last_;
}

}  // namespace twin::observer
