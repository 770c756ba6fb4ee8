#include "twin/observer/filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace twin::observer {

Filter::Filter(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o,
               bool dependent_ok)
    : model_(std::move(model)), options_(o) {
  dependent_ = o.integrator.formulation == mbs::Formulation::penalty;
  if (o.integrator.formulation != mbs::Formulation::matrix_r && !(dependent_ && dependent_ok))
    throw std::invalid_argument(model_->where() + ": the " + (dependent_ ? "errorEKF, EKF and CD-EKF" : "filters") +
                                " run on the matrix-R formulation (their state is the independent coordinates)" +
                                (dependent_ ? "; the UKF and SSUKF run on the penalty formulation too" : ""));
  if (dependent_ && o.force_estimation)
    throw std::invalid_argument("filter: force estimation needs the matrix-R formulation (the force lives on the independent coordinates)");
  if (!(o.dt > 0.0)) throw std::invalid_argument("filter: dt must be positive");
  if (!(o.acceleration_psd >= 0.0)) throw std::invalid_argument("filter: acceleration_psd must be >= 0");
  for (const auto& [name, q] : o.acceleration_psd_of) {
    if (model_->coordinate_index(name) < 0)
      throw std::invalid_argument("filter: acceleration_psd of '" + name + "', which is no coordinate of " + model_->where());
    if (!(q >= 0.0)) throw std::invalid_argument("filter: acceleration_psd of '" + name + "' must be >= 0");
  }
  for (const auto& s : sensors) {
    sensors_.emplace_back(*model_, s);
    reads_accelerations_ = reads_accelerations_ || sensors_.back().reads_accelerations();
  }
  if (o.force_estimation && !(o.force_psd > 0.0)) throw std::invalid_argument("filter: force_psd must be positive with force estimation");
  order_ = o.force_estimation ? 3 : 2;
  // The penalty step at a filter's dt converges in full Newton: the five-bar at 5 ms takes
  // 4.1 iterations and no retries, where modified Newton takes 9.5 and retries 30 % of its
  // steps in halves (twinctl simulate --formulation penalty --dt 0.005 [--full-newton]).
  if (dependent_) options_.integrator.full_newton = true;
  if (!(o.step_tolerance > 0.0) || !(o.step_acceleration_tolerance > 0.0))
    throw std::invalid_argument("filter: the step tolerances must be positive");
  options_.integrator.tolerance = o.step_tolerance;
  options_.integrator.acceleration_tolerance = o.step_acceleration_tolerance;
  integ_ = mbs::make_integrator(model_, options_.integrator);
}

void Filter::initialize(const mbs::Data& d0, double sigma_z, double sigma_zd, double sigma_zdd) {
  start(d0);
  const Eigen::Index n = independent_count();
  Eigen::VectorXd sigma0(order_ * n);
  sigma0 << Eigen::VectorXd::Constant(n, sigma_z), Eigen::VectorXd::Constant(n, sigma_zd),
      Eigen::VectorXd::Constant((order_ - 2) * n, sigma_zdd);
  finish_start(sigma0);
}

void Filter::initialize(const mbs::Data& d0, const Eigen::VectorXd& sigma0) {
  start(d0);
  finish_start(sigma0);
}

void Filter::start(const mbs::Data& d0) {
  d_ = d0;
  deferred_ = view_valid_ = false;
  if (options_.inputs) options_.inputs(d_.t, d_);
  integ_->initialize(d_);
  if (dependent_) {
    // The model's independent coordinates, for R: a matrix-R integrator of the same model.
    mbs::IntegratorOptions o = options_.integrator;
    o.formulation = mbs::Formulation::matrix_r;
    basis_integ_ = mbs::make_integrator(model_, o);
    basis_scratch_ = d_;
    basis_integ_->initialize(basis_scratch_);
    basis_coords_ = basis_integ_->independent();
    coords_.resize(static_cast<size_t>(model_->nq));
    for (int i = 0; i < model_->nq; ++i) coords_[static_cast<size_t>(i)] = i;
  } else {
    coords_ = integ_->independent();
    basis_coords_ = coords_;
  }
  nz_ = static_cast<int>(coords_.size());
}

const Eigen::MatrixXd& Filter::tangent_basis(const mbs::Data& d) {
  basis_scratch_ = d;
  if (!basis_integ_->conform_to_independent(basis_scratch_, &basis_R_))
    throw std::runtime_error(name() + ": the estimate lies too far from the constraints to take R at t = " + std::to_string(d.t) + " s");
  return basis_R_;
}

void Filter::finish_start(const Eigen::VectorXd& sigma0) {
  const Eigen::Index nb = independent_count();
  if (sigma0.size() != order_ * nb) {
    std::ostringstream os;
    os << name() << ": " << sigma0.size() << " initial standard deviations for " << order_ * nb << " states (z, zd"
       << (order_ == 3 ? ", zdd" : "") << " of " << nb << " independent coordinates)";
    throw std::invalid_argument(os.str());
  }
  if (order_ == 3) d_.applied_force = Eigen::VectorXd::Zero(model_->nq);
  psd_ = Eigen::VectorXd::Constant(nb, options_.acceleration_psd);
  for (const auto& [coord, q] : options_.acceleration_psd_of) {
    const int c = model_->coordinate_index(coord);
    const auto& z = basis_coords_;
    const auto it = std::find(z.begin(), z.end(), c);
    if (it == z.end())
      throw std::invalid_argument(name() + ": acceleration_psd of '" + coord + "', which is not an independent coordinate (filter.independent)");
    psd_[it - z.begin()] = q;
  }
  if (dependent_) {
    const Eigen::MatrixXd& R = tangent_basis(d_);
    const Eigen::Index n = nz_;
    P_ = Eigen::MatrixXd::Zero(2 * n, 2 * n);
    P_.topLeftCorner(n, n) = R * sigma0.head(nb).array().square().matrix().asDiagonal() * R.transpose();
    P_.bottomRightCorner(n, n) = R * sigma0.tail(nb).array().square().matrix().asDiagonal() * R.transpose();
    add_violation(R, P_);
  } else {
    P_ = sigma0.array().square().matrix().asDiagonal();
  }
  saved_ = d_;
  counts_ = FilterCounts{};
  problem_.clear();
}

mbs::StepReport step_with_retries(mbs::Integrator& integ, mbs::Data& d, double h, const InputFunction& inputs, long& steps,
                                  long& retries, int max_halvings) {
  // (A step that fails leaves d as it found it: the integrators restore their start.)
  if (inputs) inputs(d.t + h, d);
  ++steps;
  mbs::StepReport rep = integ.step(d, h);
  if (rep.converged || max_halvings <= 0) return rep;
  ++retries;
  rep = step_with_retries(integ, d, 0.5 * h, inputs, steps, retries, max_halvings - 1);
  if (!rep.converged) return rep;
  return step_with_retries(integ, d, 0.5 * h, inputs, steps, retries, max_halvings - 1);
}

mbs::StepReport Filter::step(mbs::Data& d, double h) {
  return step_with_retries(*integ_, d, h, options_.inputs, counts_.steps, counts_.retried);
}

void Filter::add_plant_noise(double h, Eigen::MatrixXd& P) {
  const double h2 = h * h, h3 = h2 * h;
  if (dependent_) {
    // W = R diag(q) R^T, through the blocks of [h^3/3, h^2/2; h^2/2, h]; and the violation
    // kept at kViolationSigma (the penalty step contracts it).
    const Eigen::MatrixXd& R = tangent_basis(d_);
    const Eigen::Index n = nz_;
    noise_W_.noalias() = R * psd_.asDiagonal() * R.transpose();
    P.topLeftCorner(n, n) += (h3 / 3.0) * noise_W_;
    P.topRightCorner(n, n) += (h2 / 2.0) * noise_W_;
    P.bottomLeftCorner(n, n) += (h2 / 2.0) * noise_W_;
    P.bottomRightCorner(n, n) += h * noise_W_;
    add_violation(R, P);
    return;
  }
  for (int k = 0; k < nz_; ++k) {
    const double q = psd_[k];
    P(k, k) += q * h3 / 3.0;
    P(k, nz_ + k) += q * h2 / 2.0;
    P(nz_ + k, k) += q * h2 / 2.0;
    P(nz_ + k, nz_ + k) += q * h;
  }
  if (order_ < 3) return;
  // White jerk of density j on (z, zd, zdd): j [h^5/20, h^4/8, h^3/6; h^4/8, h^3/3, h^2/2;
  // h^3/6, h^2/2, h].
  const double j = options_.force_psd;
  const double c[3][3] = {{h3 * h2 / 20.0, h2 * h2 / 8.0, h3 / 6.0}, {h2 * h2 / 8.0, h3 / 3.0, h2 / 2.0}, {h3 / 6.0, h2 / 2.0, h}};
  for (int k = 0; k < nz_; ++k)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) P(a * nz_ + k, b * nz_ + k) += j * c[a][b];
}

void Filter::add_violation(const Eigen::MatrixXd& R, Eigen::MatrixXd& P) {
  // eps^2 (I - R (R^T R)^-1 R^T) on the coordinates and on the velocities: the directions
  // the constraints forbid, none where the model has no constraints.
  const Eigen::Index n = nz_;
  const Eigen::MatrixXd RtR = R.transpose() * R;
  noise_W_.noalias() = -R * RtR.ldlt().solve(R.transpose());
  noise_W_.diagonal().array() += 1.0;
  const double v = kViolationSigma * kViolationSigma;
  P.topLeftCorner(n, n) += v * noise_W_;
  P.bottomRightCorner(n, n) += v * noise_W_;
}

void Filter::read_x(const mbs::Data& d, Eigen::Ref<Eigen::VectorXd> x) const {
  const auto& z = coords_;
  for (int k = 0; k < nz_; ++k) {
    x[k] = d.q[z[static_cast<size_t>(k)]];
    x[nz_ + k] = d.qd[z[static_cast<size_t>(k)]];
    if (order_ == 3) x[2 * nz_ + k] = d.qdd[z[static_cast<size_t>(k)]];
  }
}

void Filter::complete(mbs::Data& d) {
  // (With force estimation the accelerations are part of the state: kept. In dependent
  // coordinates move() solved them.)
  if (reads_accelerations_ && order_ == 2 && !dependent_) integ_->solve_dynamics(d);
}

void Filter::add_dependent(Eigen::VectorXd& delta, Eigen::VectorXd& x) const {
  for (int k = 0; k < nz_; ++k) delta[coords_[static_cast<size_t>(k)]] = 0.0;  // (the state's own: move_state())
  x += delta;
}

void Filter::move_state(mbs::Data& d, const Eigen::VectorXd& dx) const {
  const auto& z = coords_;
  for (int k = 0; k < nz_; ++k) {
    d.q[z[static_cast<size_t>(k)]] += dx[k];
    d.qd[z[static_cast<size_t>(k)]] += dx[nz_ + k];
    if (order_ == 3) d.qdd[z[static_cast<size_t>(k)]] += dx[2 * nz_ + k];
  }
}

bool Filter::move(mbs::Data& d, const Eigen::VectorXd& dx, Eigen::MatrixXd* R, const Eigen::MatrixXd* start) {
  if (start && !dependent_) {
    start_dq_.noalias() = *start * dx.head(nz_);
    add_dependent(start_dq_, d.q);
  }
  move_state(d, dx);
  // Dependent coordinates: back onto the constraints, the nearest consistent state (a
  // sigma point 4 sigma out along a tangent is off them to second order, 0.1 m on the
  // five-bar's cranks at the pi/16 start, and neither the penalty step nor an accelerometer
  // model survives that), with the accelerations of the dynamics.
  if (dependent_) return d.q.allFinite() && d.qd.allFinite() && integ_->project(d);
  return integ_->conform_to_independent(d, R);
}

bool Filter::shift(mbs::Data& d, const Eigen::VectorXd& dx, const Eigen::MatrixXd* start) {
  if (order_ < 3) return move(d, dx, nullptr, start);
  if (!move(d, dx, &shift_R_, start)) return false;
  // M R by the model's mass blocks (the inertial force elements' share is left out).
  shift_MR_.setZero(model_->nq, nz_);
  for (const auto& b : model_->mass)
    for (size_t a = 0; a < b.dofs.size(); ++a)
      for (size_t c = 0; c < b.dofs.size(); ++c)
        shift_MR_.row(b.dofs[a]) += b.M(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(c)) * shift_R_.row(b.dofs[c]);
  const Eigen::VectorXd f = shift_R_.transpose() * (shift_MR_ * dx.tail(nz_));
  const auto& z = coords_;
  for (int k = 0; k < nz_; ++k) d.applied_force[z[static_cast<size_t>(k)]] += f[k];
  return true;
}

void Filter::predict_to(double t) {
  if (deferred_ && view_failed_) refuse_deferred();
  // (A step that would end within 1 ns of t ends at t.)
  while (t - d_.t > 1e-9) {
    const double h = std::min(options_.dt, t - d_.t);
    try {
      propagate(h);
    } catch (const std::runtime_error&) {
      if (!deferred_) throw;
      refuse_deferred();  // (a corrected state that does not assemble fails its step; the step left d_ as it was)
      continue;
    }
    deferred_ = view_valid_ = view_failed_ = false;  // (the step ends consistent)
  }
}

bool Filter::move_first_order(mbs::Data& d, const Eigen::VectorXd& dx, const Eigen::MatrixXd* start) {
  if (!start || order_ != 2 || dependent_) return false;
  start_dq_.noalias() = *start * dx.head(nz_);
  if (!(start_dq_.lpNorm<Eigen::Infinity>() <= kDeferMove)) return false;  // (and not NaN)
  start_dv_.noalias() = *start * dx.segment(nz_, nz_);
  if (!start_dv_.allFinite()) return false;
  add_dependent(start_dq_, d.q);
  add_dependent(start_dv_, d.qd);
  move_state(d, dx);
  return true;
}

const mbs::Data& Filter::consistent_estimate() const {
  if (!view_valid_) {
    view_ = d_;
    view_failed_ = !integ_->conform_to_independent(view_, nullptr);
    if (view_failed_) view_ = saved_;  // (the estimate before the correction, until it is refused)
    view_valid_ = true;
  }
  return view_;
}

void Filter::settle() {
  if (!deferred_) return;
  const mbs::Data& e = consistent_estimate();
  if (view_failed_) {
    refuse_deferred();
    return;
  }
  d_ = e;
  deferred_ = view_valid_ = false;
  corrected();  // (the integrator's history follows the settled state)
}

void Filter::refuse_deferred() {
  d_ = saved_;
  P_.swap(P_next_);  // (correct() swapped them: P_next_ holds the covariance before the correction)
  --counts_.updates;
  --counts_.deferred;
  counts_.measurements -= deferred_used_;
  ++counts_.failed;
  problem_ = "t = " + std::to_string(d_.t) + " s: the corrected state does not assemble; correction refused";
  deferred_ = view_valid_ = view_failed_ = false;
  corrected();
}

const UpdateOutcome& Filter::correct(const std::vector<Measurement>& ms) {
  last_.clear();
  std::vector<int>& which = which_;
  std::vector<double>& values = values_;
  which.clear();
  values.clear();
  for (const auto& me : ms) {
    if (me.sensor < 0 || me.sensor >= static_cast<int>(sensors_.size()))
      throw std::invalid_argument(name() + ": measurement of sensor " + std::to_string(me.sensor) + ", which does not exist");
    if (!std::isfinite(me.value)) {
      ++counts_.not_finite;
      continue;
    }
    which.push_back(me.sensor);
    values.push_back(me.value);
  }
  if (which.empty()) return last_;
  settle();
  const Eigen::Index m = static_cast<Eigen::Index>(which.size());
  Eigen::MatrixXd& H = H_;
  Eigen::VectorXd& yhat = yhat_;
  linearize(which, H, yhat);
  Eigen::VectorXd& nu = nu_;
  Eigen::VectorXd& r = r_;
  nu.resize(m);
  r.resize(m);
  for (Eigen::Index a = 0; a < m; ++a) {
    const Sensor& s = sensors_[static_cast<size_t>(which[static_cast<size_t>(a)])];
    nu[a] = values[static_cast<size_t>(a)] - yhat[a];
    r[a] = s.filter_sigma() * s.filter_sigma();
  }
  Eigen::MatrixXd& P = P_next_;
  P = P_;
  Eigen::VectorXd& dx = dx_;
  std::string why;
  if (!joseph_update(P, H, r, nu, options_.gate, dx, last_, &why, joseph_)) {
    ++counts_.failed;
    problem_ = "t = " + std::to_string(d_.t) + " s: " + why;
    return last_;
  }
  counts_.gated += last_.gated;
  if (last_.used == 0) return last_;
  saved_ = d_;
  if (defer_consistency_ && move_first_order(d_, dx, estimate_basis())) {
    deferred_ = true;
    view_valid_ = view_failed_ = false;
    deferred_used_ = last_.used;
    ++counts_.deferred;
  } else if (!shift(d_, dx, estimate_basis())) {
    d_ = saved_;
    ++counts_.failed;
    problem_ = "t = " + std::to_string(d_.t) + " s: the corrected state does not assemble; correction refused";
    return last_;
  }
  corrected();
  P_.swap(P);
  ++counts_.updates;
  counts_.measurements += last_.used;
  if (!covariance_ok(P_, &why, joseph_.llt)) {
    ++counts_.covariance_bad;
    problem_ = "t = " + std::to_string(d_.t) + " s: " + why;
  }
  return last_;
}

}  // namespace twin::observer

namespace twin::observer {

const Eigen::MatrixXd& Filter::state_directions() {
  const Eigen::Index n = model_->nq;
  if (dependent_) {
    directions_ = Eigen::MatrixXd::Identity(n, n);
    return directions_;
  }
  // The errorEKF keeps R of its last linearization (at the predicted state, one step
  // before: first-order close); the others take it at the estimate.
  if (const Eigen::MatrixXd* R = estimate_basis(); R && R->rows() == n && R->cols() == nz_) {
    directions_ = *R;
    return directions_;
  }
  if (!basis_integ_) {
    // (A matrix-R filter without its own R, the EKF or a sigma-point filter: a matrix-R
    // integrator of the same model gives R at the estimate, as in dependent coordinates.)
    mbs::IntegratorOptions o = options_.integrator;
    o.formulation = mbs::Formulation::matrix_r;
    basis_integ_ = mbs::make_integrator(model_, o);
    basis_scratch_ = d_;
    basis_integ_->initialize(basis_scratch_);
  }
  if (basis_integ_->independent() != coords_) {
    // (Its QR at this state chose other independent coordinates than the filter's at its
    // start: its R would not be dq/dz of this state. Unknown: NaN.)
    directions_ = Eigen::MatrixXd::Constant(n, nz_, std::numeric_limits<double>::quiet_NaN());
    return directions_;
  }
  directions_ = tangent_basis(estimate());
  return directions_;
}

void Filter::coordinate_std(Eigen::VectorXd& q_std, Eigen::VectorXd& qd_std) {
  const Eigen::MatrixXd& T = state_directions();
  const Eigen::Index n = nz_;
  const auto diag = [&](Eigen::Index block) {
    const Eigen::MatrixXd TP = T * P_.block(block * n, block * n, n, n);
    return (TP.cwiseProduct(T)).rowwise().sum().cwiseMax(0.0).cwiseSqrt().eval();
  };
  q_std = diag(0);
  qd_std = diag(1);
}

std::vector<double> Filter::std_of(const std::function<std::vector<double>(const mbs::Data&)>& f) {
  const Eigen::MatrixXd& T = state_directions();
  const Eigen::Index n = nz_;
  const mbs::Data& e = estimate();
  const std::vector<double> f0 = f(e);
  const auto m = static_cast<Eigen::Index>(f0.size());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, 2 * n);
  std_scratch_ = e;
  // Forward differences along each direction, a step of 1e-6 of the coordinates' and the
  // velocities' scale: truncation ~1e-6 relative (of a standard deviation, far below what
  // P itself is known to), at half the evaluations of central differences (the tire forces
  // of a car's outputs cost more than its filter update otherwise).
  const double sq = 1e-6 * std::max(1.0, e.q.lpNorm<Eigen::Infinity>());
  const double sv = 1e-6 * std::max(1.0, e.qd.lpNorm<Eigen::Infinity>());
  for (Eigen::Index k = 0; k < n; ++k) {
    for (int block = 0; block < 2; ++block) {
      Eigen::VectorXd& x = block == 0 ? std_scratch_.q : std_scratch_.qd;
      const Eigen::VectorXd& x0 = block == 0 ? e.q : e.qd;
      const double h = block == 0 ? sq : sv;
      x = x0 + h * T.col(k);
      const std::vector<double> up = f(std_scratch_);
      x = x0;
      for (Eigen::Index i = 0; i < m; ++i)
        J(i, block * n + k) = (up[static_cast<std::size_t>(i)] - f0[static_cast<std::size_t>(i)]) / h;
    }
  }
  const Eigen::MatrixXd JP = J * P_.topLeftCorner(2 * n, 2 * n);
  std::vector<double> out(static_cast<std::size_t>(m));
  for (Eigen::Index i = 0; i < m; ++i) out[static_cast<std::size_t>(i)] = std::sqrt(std::max(0.0, JP.row(i).dot(J.row(i))));
  return out;
}

}  // namespace twin::observer
