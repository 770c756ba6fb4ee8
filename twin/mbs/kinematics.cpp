// Kinematic problems in natural coordinates: assembly from approximate positions,
// consistent velocities and accelerations. Redundant constraints (which natural
// coordinates invite) are handled by least squares with a small Levenberg-Marquardt
// damping, and by augmented-Lagrangian iterations for the projections.
#include <cmath>
#include <sstream>

#include "twin/mbs/formulation.hpp"

namespace twin::mbs {

FormulationBase::FormulationBase(std::shared_ptr<const Model> m, const IntegratorOptions& o)
    : Integrator(std::move(m), o), sys_(*model_, o.solver, o.dense_below) {
  mass_scale_ = sys_.mean_mass_diagonal();
  for (int i = 0; i < model_->nq; ++i) {
    const bool angle = model_->coords[static_cast<size_t>(i)].kind == CoordinateKind::angle;
    if (model_->coords[static_cast<size_t>(i)].kind == CoordinateKind::distance) distance_coords_.push_back(i);
    if (!angle) scaled_coords_.push_back(i);
  }
  point_axes_.resize(static_cast<size_t>(model_->dim));
  for (const PointInfo& p : model_->points)
    if (!p.fixed)
      for (int k = 0; k < model_->dim; ++k) point_axes_[static_cast<size_t>(k)].push_back(p.coord + k);
  const int n = model_->nq, c = model_->nc;
  r_ = dq_ = w_ = Eigen::VectorXd::Zero(n);
  start_q_ = start_qd_ = start_qdd_ = pred_qd_ = e_ = Eigen::VectorXd::Zero(n);
  start_lambda_ = Eigen::VectorXd::Zero(c);
  sigma_ = Eigen::VectorXd::Zero(c);
  // Row norms of Phi_q at the initial positions, from the element Jacobian blocks.
  row_scale_ = Eigen::VectorXd::Constant(c, mass_scale_);
  if (c > 0) {
    Data d0(*model_);
    sys_.eval_constraints(ctx(d0, d0.q, d0.qd, 0.0), true);
    const Eigen::VectorXd norms = sys_.row_norms_squared();
    double mean = 0.0;
    int k = 0;
    for (Eigen::Index r = 0; r < c; ++r)
      if (norms[r] > 0.0) {
        mean += norms[r];
        ++k;
      }
    mean = k ? mean / k : 1.0;
    for (Eigen::Index r = 0; r < c; ++r)
      row_scale_[r] = mass_scale_ / std::max(norms[r], 1e-6 * mean);
  }
  fill_alpha(1e8, alpha_kin_);
  if (options_.alpha > 0.0) alpha_kin_ = Eigen::VectorXd::Constant(c, std::max(options_.alpha, 1e8 * mass_scale_));
}

void FormulationBase::save_start(const Data& d) {
  start_q_ = d.q;
  start_qd_ = d.qd;
  start_qdd_ = d.qdd;
  start_lambda_ = d.lambda;
}

void FormulationBase::advance_force_states(Data& d, double dt) const {
  if (model_->force_state_size == 0) return;
  EvalContext x = sys_.context(d, d.q.data(), d.qd.data(), d.t);
  x.dt = dt;
  // Every element reads the states at the start of the step: update a copy, then commit.
  scratch_state_ = d.force_state;
  for (const auto& f : model_->forces)
    if (f->state_size() > 0) f->advance_state(x, scratch_state_.data() + f->state_offset());
  d.force_state.swap(scratch_state_);
}

void FormulationBase::begin_trapezoidal_step(Data& d, double dt) {
  save_start(d);
  pred_qd_ = d.qd + dt * d.qdd;
  e_.setZero();
  d.q += dt * d.qd + 0.5 * dt * dt * d.qdd;
  // Unit vectors turning fast (a spinning wheel's rim vectors) are turned, not
  // extrapolated along their tangent: the extrapolation leaves them off the unit sphere and
  // behind by (omega dt)^3 / 6 (6e-5 rad at 70 rad/s and 1 ms), which the Newton
  // iteration then has to take out against the stiff penalty of their rows. Turned about
  // u x u' by 2 atan(|u'| dt / 2) + (u' . u'') / |u'| dt^2 / 2: the first term is the turn
  // of the trapezoidal rule's own uniform rotation (a Cayley rotation, |u'| kept: the
  // free-body test of mbs_engine_test.cpp), the second the tangential change of the rate.
  // The car at 20 m/s then takes 2 iterations instead of 4, and its J-turn (78 m) ends
  // 1 um from the tightly converged run's end. Through the correction e, so the rates
  // stay the trapezoidal rule's.
  const int dim = model_->dim;
  for (const VectorInfo& v : model_->vectors) {
    if (v.fixed) continue;
    Vec3 u = Vec3::Zero(), ud = Vec3::Zero(), udd = Vec3::Zero();
    for (int k = 0; k < dim; ++k) u[k] = start_q_[v.coord + k], ud[k] = start_qd_[v.coord + k], udd[k] = start_qdd_[v.coord + k];
    const Vec3 n = u.cross(ud);
    const double rate = n.norm();  // |u'| for a unit u
    if (!(rate * dt > 1e-3)) continue;  // slower: the extrapolation is as good
    const double phi = 2.0 * std::atan(0.5 * rate * dt) + 0.5 * (ud.dot(udd) / rate) * dt * dt;
    const Vec3 axis = n / rate;
    const Vec3 turned = std::cos(phi) * u + std::sin(phi) * axis.cross(u);
    for (int k = 0; k < dim; ++k) {
      const double delta = turned[k] - d.q[v.coord + k];
      d.q[v.coord + k] += delta;
      e_[v.coord + k] += delta;
    }
  }
}

StepReport FormulationBase::fail(Data& d, StepReport& rep, int iterations, const char* why) const {
  std::ostringstream os;
  os << name_ << ": " << why << " in the step from t = " << d.t << " s: " << iterations
     << " iterations, last update " << rep.residual;
  rep.converged = false;
  rep.iterations = iterations;
  rep.message = os.str();
  d.q = start_q_;
  d.qd = start_qd_;
  d.qdd = start_qdd_;
  d.lambda = start_lambda_;
  return rep;
}

void FormulationBase::tangent_times(const double* v, double dt, double* out) {
  std::fill_n(out, model_->nq, 0.0);
  sys_.tangent_add(dt / 2.0, dt * dt / 4.0, v, out);
}

void FormulationBase::fill_alpha(double factor, Eigen::VectorXd& alpha) const {
  if (options_.alpha > 0.0)
    alpha = Eigen::VectorXd::Constant(model_->nc, options_.alpha);
  else
    alpha = factor * row_scale_;
}

void FormulationBase::singular(int column, const char* what) const {
  const Model& m = *model_;
  std::ostringstream os;
  const bool known = column >= 0 && column < m.nq;
  const std::string at = known && static_cast<size_t>(column) < m.coord_where.size() ? m.coord_where[static_cast<size_t>(column)] : "";
  os << (at.empty() ? m.where() : at) << ": " << what << " is singular at coordinate '"
     << (known ? m.coords[static_cast<size_t>(column)].name : std::string("?"))
     << "': it has no mass and no constraint determines it (or the constraints are degenerate there)";
  throw KinematicsError(os.str());
}

std::string FormulationBase::worst_constraint(const Eigen::VectorXd& phi) const {
  const Model& m = *model_;
  Eigen::Index worst = 0;
  phi.cwiseAbs().maxCoeff(&worst);
  for (size_t i = 0; i < m.constraints.size(); ++i) {
    const int r0 = m.constraint_row[i], r1 = r0 + m.constraints[i]->rows();
    if (worst >= r0 && worst < r1) {
      std::ostringstream os;
      os << "constraint " << m.constraints[i]->label();
      if (i < m.constraint_where.size() && !m.constraint_where[i].empty()) os << " at " << m.constraint_where[i];
      os << " (residual " << phi[worst] << ")";
      return os.str();
    }
  }
  return "?";
}

void FormulationBase::solve_positions(Data& d, bool keep_given) {
  const Model& m = *model_;
  const int n = m.nq;
  static const std::vector<int> kNone;
  const std::vector<int>& given = keep_given ? m.given_positions : kNone;
  const Eigen::VectorXd q_given = d.q;
  double mu = 1e-3;
  const double tol = 1e-12;
  double cost = -1.0;
  bool rejected = false;
  dq_.setZero();
  for (int it = 0; it < 200; ++it) {
    const EvalContext x = ctx(d, d.q, d.qd, d.t);
    sys_.eval_constraints(x, true);
    double gsum = 0.0;
    for (int g : given) gsum += std::pow(d.q[g] - q_given[g], 2);
    const double c_now = sys_.phi.squaredNorm() + gsum;
    if (sys_.phi.lpNorm<Eigen::Infinity>() < tol && std::sqrt(gsum) < tol) return;
    if (cost >= 0.0 && c_now > cost) {
      mu *= 10.0;  // the last step went uphill: undo it, damp more
      d.q -= dq_;
      dq_.setZero();
      rejected = true;
      if (mu > 1e8) break;
      continue;
    }
    cost = c_now;
    if (!rejected) mu = std::max(mu * 0.1, 1e-12);
    rejected = false;
    // (Phi_q^T Phi_q + G + mu I) dq = -(Phi_q^T Phi + G (q - q_given))
    sys_.assemble(0.0, 0.0, 0.0, 1.0, nullptr);
    r_.setZero();
    sys_.jac_transpose_add(sys_.phi.data(), r_.data());
    for (int g : given) {
      sys_.add_diagonal(g, 1.0);
      r_[g] += d.q[g] - q_given[g];
    }
    for (int i = 0; i < n; ++i) sys_.add_diagonal(i, mu);
    int failed = -1;
    if (!sys_.factorize(&failed)) {
      mu *= 10.0;
      continue;
    }
    r_ = -r_;
    sys_.solve(r_.data(), dq_.data());
    d.q += dq_;
  }
  const EvalContext x = ctx(d, d.q, d.qd, d.t);
  sys_.eval_constraints(x, false);
  throw KinematicsError(m.where() + ": the initial positions do not assemble: worst is " +
                        worst_constraint(sys_.phi) +
                        "; check the initial positions, lengths and given coordinates");
}

void FormulationBase::solve_velocities(Data& d, bool keep_given) {
  const Model& m = *model_;
  const int n = m.nq;
  static const std::vector<int> kNone;
  const std::vector<int>& given = keep_given ? m.given_velocities : kNone;
  const Eigen::VectorXd& alpha = alpha_kin_;
  const double alpha_g = 1e8 * mass_scale_;  // the given velocities
  const double eps = 1e-8 * mass_scale_;  // makes W definite on massless coordinates
  const EvalContext x = ctx(d, d.q, d.qd, d.t);
  sys_.eval_constraints(x, true);
  sys_.eval_time_terms(x);
  sys_.eval_inertia(x);  // the metric M includes the inertial elements' blocks
  // The given velocities held at d's own values (as solve_positions holds d's given
  // coordinates): the model file's initial velocities for a state fresh from the model, the
  // state's own for one that was run (a twin's settled start).
  const Eigen::VectorXd qd_target = d.qd;
  // (M + eps I + alpha (Phi_q^T Phi_q + G)) qd = (M + eps) qd0 - Phi_q^T (alpha Phi_t + sigma)
  //                                               + G (alpha v_g - sigma_g)
  sys_.assemble(1.0, 0.0, 0.0, 1.0, alpha.data());
  for (int i = 0; i < n; ++i) sys_.add_diagonal(i, eps);
  for (int g : given) sys_.add_diagonal(g, alpha_g);
  int failed = -1;
  if (!sys_.factorize(&failed)) singular(failed, "the velocity problem");
  sigma_.setZero();
  Eigen::VectorXd sigma_g = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(given.size()));
  Eigen::VectorXd wq(m.nc);
  double viol = 0.0;
  for (int it = 0; it < 50; ++it) {
    r_.setZero();
    sys_.tangent_add(0.0, 0.0, qd_target.data(), r_.data());  // (M + the inertial blocks) qd_target
    r_ += eps * qd_target;
    wq = alpha.cwiseProduct(sys_.phi_t) + sigma_;
    w_.setZero();
    sys_.jac_transpose_add(wq.data(), w_.data());
    r_ -= w_;
    for (size_t k = 0; k < given.size(); ++k) {
      const int g = given[k];
      r_[g] += alpha_g * qd_target[g] - sigma_g[static_cast<Eigen::Index>(k)];
    }
    sys_.solve(r_.data(), d.qd.data());
    sys_.jac_times(d.qd.data(), wq.data());
    wq += sys_.phi_t;
    viol = wq.size() ? wq.lpNorm<Eigen::Infinity>() : 0.0;
    sigma_ += alpha.cwiseProduct(wq);
    for (size_t k = 0; k < given.size(); ++k) {
      const int g = given[k];
      const double e = d.qd[g] - qd_target[g];
      sigma_g[static_cast<Eigen::Index>(k)] += alpha_g * e;
      viol = std::max(viol, std::abs(e));
    }
    if (viol < 1e-13 * std::max(1.0, d.qd.lpNorm<Eigen::Infinity>())) return;
  }
  // Given velocities that the constraints do not allow: the two multipliers fight and
  // neither holds. Left as they are (the steps' projections make the velocities
  // consistent, as the run always did), and said.
  if (given.empty() || viol < 1e-6 * std::max(1.0, d.qd.lpNorm<Eigen::Infinity>())) return;
  int worst = given.front();
  double moved = 0.0;
  for (int g : given)
    if (std::abs(d.qd[g] - qd_target[g]) > moved) moved = std::abs(d.qd[g] - qd_target[g]), worst = g;
  sys_.jac_times(d.qd.data(), wq.data());
  wq += sys_.phi_t;
  std::ostringstream os;
  os << m.where() << ": the given initial velocities do not satisfy the constraints: the velocity problem leaves "
     << worst_constraint(wq) << ", and the given velocity of '" << m.coords[static_cast<size_t>(worst)].name
     << "' at " << d.qd[worst] << " instead of " << qd_target[worst]
     << "; the steps' projections make them consistent (give consistent initial velocities, or fewer)";
  initial_warning_ = os.str();
}

void FormulationBase::solve_accelerations(Data& d) {
  const Model& m = *model_;
  const Eigen::VectorXd& alpha = alpha_kin_;
  EvalContext x = ctx(d, d.q, d.qd, d.t);
  sys_.eval_constraints(x, true);
  sys_.eval_time_terms(x);
  sys_.eval_jdot(x);
  // Q at qdd = 0: the inertial elements' share, -M_e qdd, moves to the matrix.
  x.qdd = nullptr;
  sys_.eval_forces(x, false);
  sys_.eval_inertia(x);
  sys_.assemble(1.0, 0.0, 0.0, 1.0, alpha.data());
  int failed = -1;
  if (!sys_.factorize(&failed)) singular(failed, "the leading matrix M + Phi_q^T alpha Phi_q");
  const Eigen::VectorXd c = sys_.jdot + sys_.phi_tt;
  Eigen::VectorXd lam = d.lambda.size() == m.nc ? d.lambda : Eigen::VectorXd::Zero(m.nc);
  Eigen::VectorXd wq(m.nc);
  for (int it = 0; it < 50; ++it) {
    r_ = sys_.Q;
    wq = lam + alpha.cwiseProduct(c);
    sys_.jac_transpose_add((-wq).eval().data(), r_.data());
    sys_.solve(r_.data(), d.qdd.data());
    sys_.jac_times(d.qdd.data(), wq.data());
    wq += c;
    lam += alpha.cwiseProduct(wq);
    if (wq.size() == 0 || wq.lpNorm<Eigen::Infinity>() < 1e-12 * std::max(1.0, d.qdd.lpNorm<Eigen::Infinity>()))
      break;
  }
  d.lambda = lam;
}

void FormulationBase::initialize(Data& d) {
  step_dt_ = 0.0;
  const Model& m = *model_;
  if (d.q.size() != m.nq || d.qd.size() != m.nq)
    throw KinematicsError(m.where() + ": state has the wrong size");
  if (!d.q.allFinite() || !d.qd.allFinite())
    throw KinematicsError(m.where() + ": initial state is not finite");
  if (d.qdd.size() != m.nq) d.qdd = Eigen::VectorXd::Zero(m.nq);
  if (d.lambda.size() != m.nc) d.lambda = Eigen::VectorXd::Zero(m.nc);
  initial_warning_.clear();
  solve_positions(d);
  solve_velocities(d);
  solve_accelerations(d);
}

bool FormulationBase::project(Data& d) {
  step_dt_ = 0.0;
  const Eigen::VectorXd q0 = d.q, qd0 = d.qd;
  try {
    solve_positions(d, false);
    solve_velocities(d, false);
    solve_accelerations(d);
  } catch (const KinematicsError&) {
    d.q = q0;
    d.qd = qd0;
    return false;
  }
  return d.q.allFinite() && d.qd.allFinite() && d.qdd.allFinite();
}

}  // namespace twin::mbs
