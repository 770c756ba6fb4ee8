#include "twin/observer/error_ekf.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace twin::observer {

ErrorEkf::ErrorEkf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o,
                   bool hold_basis)
    : Filter(std::move(model), sensors, o) {
  // The errorEKF steps its estimate from z and zd alone: a correction's dependent
  // coordinates wait for a read of the estimate (Filter::estimate(); the car at 1 kHz: the
  // position and velocity problems, 22 % of its filter step, only for the states read).
  // The EKF forms step probes from the estimate's dependent coordinates: they do not.
  defer_consistency_ = hold_basis;
  // F held for transition_interval is the linearization of one step taken then: the
  // step's own R and Newton matrix of that time serve as long (the car: their nz solves
  // and nz tangent products once every 5 steps; its RMSE the same to 10 digits).
  if (hold_basis && o.transition == FilterOptions::Transition::tangent && o.transition_interval > 0.0) {
    options_.integrator.basis_interval = o.transition_interval;
    integ_ = mbs::make_integrator(model_, options_.integrator);
  }
}

void ErrorEkf::propagate(double h) {
  const mbs::StepReport rep = step(d_, h);
  if (!rep.converged) throw std::runtime_error(name() + " prediction: " + rep.message);
  basis_fresh_ = true;
  const Eigen::Index n = nz_, L = state_size();
  if (F_.rows() != L) {
    F_ = Eigen::MatrixXd::Identity(L, L);
    Ft_ = F_;
  }
  // The tangent transition, taken again once it is transition_interval old (or for
  // another h); else F = [I, h I; 0, I] (with force estimation [I, h I, h^2/2 I; 0, I,
  // h I; 0, 0, I]).
  bool tangent = false;
  if (options_.transition == FilterOptions::Transition::tangent && order_ == 2) {
    // (With the basis held, F is taken with it: at the steps that took R and the tangents.)
    const bool keep = options_.integrator.basis_interval > 0.0 ? integ_->basis_age() > 0.0
                                                                : tangent_age_ + h <= options_.transition_interval * (1.0 + 1e-9);
    if (tangent_F_ && h == tangent_h_ && keep) {
      tangent_age_ += h;
      tangent = true;
    } else if (tangent_transition(h)) {
      tangent_age_ = h;
      tangent_h_ = h;
      tangent = true;
    }
  }
  if (!tangent) {
    tangent_F_ = false;
    for (Eigen::Index k = 0; k < n; ++k) {
      F_(k, n + k) = h;
      if (order_ == 3) {
        F_(n + k, 2 * n + k) = h;
        F_(k, 2 * n + k) = 0.5 * h * h;
      }
    }
  }
  if (tangent) {
    // P <- F P F^T by F's structure, F = E + [h^2/4 I; h/2 I] S with E = [I, hI; 0, I] and
    // S = [sx, sv] (tangent_transition): the products are those with S (n x 2n), half of
    // F's (the car: 22 k multiplications instead of 33 k).
    const double hh = tangent_h_;
    SP_.noalias() = S_ * P_;  // (n x 2n)
    Ft_ = P_;                 // F P = E P + [h^2/4 SP; h/2 SP]
    Ft_.topRows(n) += hh * P_.bottomRows(n);
    Ft_.topRows(n) += (0.25 * hh * hh) * SP_;
    Ft_.bottomRows(n) += (0.5 * hh) * SP_;
    SP_.noalias() = Ft_ * S_.transpose();  // (2n x n): (F P) F^T = (F P) E^T + [h^2/4 AS, h/2 AS]
    P_ = Ft_;
    P_.leftCols(n) += hh * Ft_.rightCols(n);
    P_.leftCols(n) += (0.25 * hh * hh) * SP_;
    P_.rightCols(n) += (0.5 * hh) * SP_;
    P_.triangularView<Eigen::StrictlyUpper>() = P_.transpose();  // (symmetric to rounding)
  } else {
    // P <- F P F^T: its lower triangle, mirrored (symmetric by construction, at half the
    // second product's flops).
    Ft_.noalias() = F_ * P_;
    P_.triangularView<Eigen::Lower>() = Ft_ * F_.transpose();
    P_.triangularView<Eigen::StrictlyUpper>() = P_.transpose();
  }
  add_plant_noise(h, P_);
}

bool ErrorEkf::tangent_transition(double h) {
  // The trapezoidal rule on M a + C v + K x = f over h, with T = M + h/2 C + h^2/4 K:
  //   a0 = M^-1 (f - C v0 - K x0),
  //   a1 = T^-1 (f - K x0 - (C + h K) v0 - (h/2 C + h^2/4 K) a0),
  //   x1 = x0 + h v0 + h^2/4 (a0 + a1),  v1 = v0 + h/2 (a0 + a1):
  // F = d(x1, v1)/d(x0, v0), A-stable as the step itself (undamped: |eigenvalues| = 1),
  // where the explicit [I, hI; -h M^-1 K, I - h M^-1 C] grows for h w > 2 (stiff tires).
  if (!integ_->independent_tangents(Mb_, Cb_, Kb_)) return false;
  const Eigen::Index n = nz_;
  const Eigen::PartialPivLU<Eigen::MatrixXd> Mlu(Mb_);
  const Eigen::MatrixXd T = Mb_ + 0.5 * h * Cb_ + 0.25 * h * h * Kb_, G = 0.5 * h * Cb_ + 0.25 * h * h * Kb_;
  const Eigen::PartialPivLU<Eigen::MatrixXd> Tlu(T);
  Ma0x_ = Mlu.solve(Kb_);
  Ma0v_ = Mlu.solve(Cb_);
  const Eigen::MatrixXd a0x = -Ma0x_, a0v = -Ma0v_;
  const Eigen::MatrixXd sx = a0x + Tlu.solve(-Kb_ - G * a0x);
  const Eigen::MatrixXd sv = a0v + Tlu.solve(-(Cb_ + h * Kb_) - G * a0v);
  if (!sx.allFinite() || !sv.allFinite()) return false;
  // F = [I + h^2/4 sx, hI + h^2/4 sv; h/2 sx, I + h/2 sv], kept as S = [sx, sv] (propagate
  // multiplies by F through it).
  S_.resize(n, 2 * n);
  S_.leftCols(n) = sx;
  S_.rightCols(n) = sv;
  tangent_F_ = true;
  return true;
}

void ErrorEkf::linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) {
  // In q-space first: y = h(q, qd) with gradients h_q, h_qd (Sensor::gradients); then
  // through the model: dq = R dz, dqd = R dzd + V dz, V = d(qd)/dz at fixed zd. So
  //   H = [h_q R + h_qd V,  h_qd R].
  // R comes with the velocity problem at the estimate; V, by central differences through
  // the position and velocity problems, only when a sensor reads velocities.
  const auto& z = integ_->independent();
  const Eigen::Index m = static_cast<Eigen::Index>(which.size()), n = model_->nq;
  H = Eigen::MatrixXd::Zero(m, state_size());
  yhat.resize(m);
  // R: the one the last step left when it was the estimate's own (1e-8 close), else from
  // the position and velocity problems at the estimate.
  if (basis_fresh_ && integ_->last_independent_basis().cols() == nz_) {
    R_ = integ_->last_independent_basis();
  } else {
    scratch_ = d_;
    if (!integ_->conform_to_independent(scratch_, &R_)) throw std::runtime_error(name() + ": the estimate does not assemble");
  }
  basis_fresh_ = false;
  bool velocities = false;
  for (int w : which) velocities = velocities || sensors_[static_cast<size_t>(w)].reads_velocities();
  // (The tangent transition leaves R's derivatives out of F; H leaves them out too: V,
  // 2 nz position and velocity problems, would cost several multibody steps.)
  if (tangent_F_) velocities = false;
  if (velocities) {
    V_.resize(n, nz_);
    for (int k = 0; k < nz_; ++k) {
      const int i = z[static_cast<size_t>(k)];
      const double eps = 1e-6 * std::max(1.0, std::abs(d_.q[i]));
      for (int s = 0; s < 2; ++s) {
        scratch_ = d_;
        scratch_.q[i] += s == 0 ? eps : -eps;
        if (!integ_->conform_velocities(scratch_))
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
  bool accelerations = false;
  for (Eigen::Index a = 0; a < m; ++a) {
    const Sensor& s = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])];
    if (s.reads_accelerations() && order_ == 2 && !tangent_F_) {
      accelerations = true;  // (rows below)
      continue;
    }
    yhat[a] = s.measure(d_);
    s.gradients(d_, hq_.data(), hqd_.data(), hqdd_.data());
    H.block(a, 0, 1, nz_) = hq_.transpose() * R_;
    if (s.reads_velocities()) {
      if (velocities) H.block(a, 0, 1, nz_) += hqd_.transpose() * V_;
      H.block(a, nz_, 1, nz_) = hqd_.transpose() * R_;
    }
    // With force estimation the accelerations are states: an accelerometer reads
    // qdd = R zdd + (the dependent accelerations' share of z and zd, left out as F leaves
    // out the dynamics' dependence on them), and its axis turns with q.
    if (s.reads_accelerations() && order_ == 3) H.block(a, 2 * nz_, 1, nz_) = hqdd_.transpose() * R_;
    // With the tangent transition, the dynamics' own linearization: zdd moves by
    // -M^-1 (K dz + C dzd) (F's approximation: R's and the constraint forces' derivatives
    // left out), and qdd by R dzdd. d_.qdd holds the dynamics' accelerations (the step's).
    if (s.reads_accelerations() && order_ == 2) {
      const Eigen::RowVectorXd g = hqdd_.transpose() * R_;
      H.block(a, 0, 1, nz_) -= g * Ma0x_;
      H.block(a, nz_, 1, nz_) -= g * Ma0v_;
    }
  }
  if (accelerations) acceleration_rows(which, H, yhat);
}

void ErrorEkf::acceleration_rows(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) {
  // An accelerometer reads the accelerations of the dynamics, which depend on z and zd
  // through the equations of motion: central differences of the reading over states
  // moved along each component of x, each assembled and its dynamics solved.
  const Eigen::Index m = static_cast<Eigen::Index>(which.size());
  auto rows = [&](const mbs::Data& d, Eigen::VectorXd& out) {
    out.resize(m);
    for (Eigen::Index a = 0; a < m; ++a) {
      const Sensor& s = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])];
      out[a] = s.reads_accelerations() ? s.measure(d) : 0.0;
    }
  };
  scratch_ = d_;
  complete(scratch_);
  Eigen::VectorXd y0, up, down;
  rows(scratch_, y0);
  Eigen::VectorXd x(state_size()), dx = Eigen::VectorXd::Zero(state_size());
  read_x(d_, x);
  for (int j = 0; j < state_size(); ++j) {
    const double eps = 1e-6 * std::max(1.0, std::abs(x[j]));
    for (int s = 0; s < 2; ++s) {
      scratch_ = d_;
      dx[j] = s == 0 ? eps : -eps;
      if (!move(scratch_, dx)) throw std::runtime_error(name() + ": the estimate does not assemble next to itself (singular position?)");
      complete(scratch_);
      rows(scratch_, s == 0 ? up : down);
    }
    dx[j] = 0.0;
    for (Eigen::Index a = 0; a < m; ++a)
      if (sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])].reads_accelerations()) H(a, j) = (up[a] - down[a]) / (2.0 * eps);
  }
  for (Eigen::Index a = 0; a < m; ++a)
    if (sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])].reads_accelerations()) yhat[a] = y0[a];
}

Ekf::Ekf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o, Form form)
    : ErrorEkf(std::move(model), sensors, o, false), form_(form) {
  if (o.force_estimation) throw std::invalid_argument("the EKF and CD-EKF have no force estimation (the errorEKF has)");
}

void Ekf::propagate(double h) {
  const Eigen::Index L = state_size(), n = nz_;
  Eigen::VectorXd x0(L), x1(L), xj(L), dx = Eigen::VectorXd::Zero(L);
  read_x(d_, x0);
  if (form_ == Form::discrete) {
    base_ = d_;
    mbs::StepReport rep = step(base_, h);
    if (!rep.converged) throw std::runtime_error(name() + " prediction: " + rep.message);
    read_x(base_, x1);
    Fd_.resize(L, L);
    for (Eigen::Index j = 0; j < L; ++j) {
      // Forward differences: the step is smooth in its start where its Newton iteration
      // takes the same path. 1e-5 of the state's largest component: truncation ~1e-5 of
      // F's curvature, round-off ~1e-16 / 1e-5 (a velocity column of a per-component
      // step would carry the positions' round-off over a smaller step: 3e-10 per entry
      // on the linear test, 1e-9 in its estimate after 2000 steps).
      const double eps = 1e-5 * std::max(1.0, x0.lpNorm<Eigen::Infinity>());
      probe_ = d_;
      dx[j] = eps;
      if (!move(probe_, dx)) throw std::runtime_error(name() + ": the estimate does not assemble next to itself (singular position?)");
      dx[j] = 0.0;
      rep = step(probe_, h);
      if (!rep.converged) throw std::runtime_error(name() + " linearization: " + rep.message);
      read_x(probe_, xj);
      Fd_.col(j) = (xj - x1) / eps;
    }
    d_ = base_;
    P_ = Fd_ * P_ * Fd_.transpose();
    P_ = 0.5 * (P_ + P_.transpose());
    add_plant_noise(h, P_);
    return;
  }
  // Continuous-discrete: A at the start of the step.
  A_ = Eigen::MatrixXd::Zero(L, L);
  A_.topRightCorner(n, n).setIdentity();
  const auto& z = integ_->independent();
  for (Eigen::Index j = 0; j < L; ++j) {
    const double eps = 1e-6 * std::max(1.0, std::abs(x0[j]));
    Eigen::VectorXd up(n), down(n);
    for (int s = 0; s < 2; ++s) {
      probe_ = d_;
      dx[j] = s == 0 ? eps : -eps;
      if (!move(probe_, dx)) throw std::runtime_error(name() + ": the estimate does not assemble next to itself (singular position?)");
      integ_->solve_dynamics(probe_);
      for (Eigen::Index k = 0; k < n; ++k) (s == 0 ? up : down)[k] = probe_.qdd[z[static_cast<size_t>(k)]];
    }
    dx[j] = 0.0;
    A_.block(n, j, n, 1) = (up - down) / (2.0 * eps);
  }
  const mbs::StepReport rep = step(d_, h);
  if (!rep.converged) throw std::runtime_error(name() + " prediction: " + rep.message);
  basis_fresh_ = true;
  // dP/dt = A P + P A^T + Qc, one RK4 step of h.
  auto rate = [&](const Eigen::MatrixXd& P) {
    Eigen::MatrixXd D = A_ * P + P * A_.transpose();
    D.bottomRightCorner(n, n).diagonal() += psd_;
    return D;
  };
  const Eigen::MatrixXd k1 = rate(P_), k2 = rate(P_ + 0.5 * h * k1), k3 = rate(P_ + 0.5 * h * k2), k4 = rate(P_ + h * k3);
  P_ += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  P_ = 0.5 * (P_ + P_.transpose());
}

}  // namespace twin::observer
