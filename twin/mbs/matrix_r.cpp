// Matrix-R formulation: independent coordinates z = B q (a subset of q: relative angles,
// or natural coordinates), velocities qd = R zd + s_v, accelerations qdd = R zdd + S, where
// R spans the null space of Phi_q ([Phi_q; B] R = [0; I]). Dynamics in z:
//   R^T M R zdd = R^T (Q - M S),
// integrated with the trapezoidal rule on z and Newton-Raphson (tangent
// R^T (M + dt/2 C + dt^2/4 K) R). Each iteration solves the position problem
// Phi(q) = 0 with B q = z, by Gauss-Newton on G = Phi_q^T Phi_q + B^T B, which also
// yields R = G^-1 B^T and S without forming [Phi_q; B] (redundant constraints are fine).
// The first iteration only needs a direction; each update moves the dependent
// coordinates too (q - R dz), so the later position problems start at their solution;
// the iteration stops on the simplified-Newton estimate of the error left
// (FormulationBase::converged) and its last update is applied, to first order.
#include <Eigen/Core>
#include <Eigen/QR>  // choose_independent
#include <cmath>
#include <limits>
#include <stdexcept>

#include "twin/mbs/formulation.hpp"

namespace twin::mbs {

namespace {

std::vector<int> choose_independent(const Model& m, System& sys, const Data& d) {
  if (!m.independent.empty()) return m.independent;
  // Columns that column-pivoted QR of Phi_q does not pick are independent.
  EvalContext x = sys.context(d, d.q.data(), d.qd.data(), d.t);
  sys.eval_constraints(x, true);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m.nc, m.nq);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(m.nq), col(m.nc);
  for (int j = 0; j < m.nq; ++j) {
    e[j] = 1.0;
    sys.jac_times(e.data(), col.data());
    J.col(j) = col;
    e[j] = 0.0;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
  qr.setThreshold(1e-9);
  const auto rank = qr.rank();
  std::vector<int> z;
  for (Eigen::Index k = rank; k < m.nq; ++k) z.push_back(qr.colsPermutation().indices()[k]);
  std::sort(z.begin(), z.end());
  return z;
}

// Solves A x = b in place (A destroyed, b becomes x) by Gaussian elimination with partial
// pivoting: for the few independent coordinates Eigen's blocked LU costs ~1500
// instructions on a 2 x 2 matrix. (The tangent R^T (M + dt/2 C + dt^2/4 K) R need not be
// definite when K is not.)
bool solve_small(Eigen::MatrixXd& A, Eigen::VectorXd& b) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Index p = k;
    for (Eigen::Index i = k + 1; i < n; ++i)
      if (std::abs(A(i, k)) > std::abs(A(p, k))) p = i;
    if (!(std::abs(A(p, k)) > 0.0)) return false;
    if (p != k) {
      A.row(k).swap(A.row(p));
      std::swap(b[k], b[p]);
    }
    const double inv = 1.0 / A(k, k);
    for (Eigen::Index i = k + 1; i < n; ++i) {
      const double l = A(i, k) * inv;
      if (l == 0.0) continue;
      for (Eigen::Index j = k + 1; j < n; ++j) A(i, j) -= l * A(k, j);
      b[i] -= l * b[k];
    }
  }
  for (Eigen::Index k = n - 1; k >= 0; --k) {
    double s = b[k];
    for (Eigen::Index j = k + 1; j < n; ++j) s -= A(k, j) * b[j];
    b[k] = s / A(k, k);
  }
  return std::isfinite(b.squaredNorm());
}

class MatrixR final : public FormulationBase {
 public:
  MatrixR(std::shared_ptr<const Model> m, const IntegratorOptions& o) : FormulationBase(std::move(m), o) {
    name_ = "matrix-R";
    const int n = model_->nq;
    s_ = sv_ = Eigen::VectorXd::Zero(n);
    c_ = Eigen::VectorXd::Zero(model_->nc);
  }

  void initialize(Data& d) override {
    FormulationBase::initialize(d);
    z_idx_ = choose_independent(*model_, sys_, d);
    const int nz = static_cast<int>(z_idx_.size());
    if (nz == 0) throw KinematicsError(model_->where() + ": matrix-R needs at least one degree of freedom");
    R_ = MR_ = Eigen::MatrixXd::Zero(model_->nq, nz);
    T_ = T1_ = Eigen::MatrixXd::Zero(nz, nz);
    z_ = zd_ = zdd_ = zdd_n_ = zpred_d_ = ez_ = f_ = dz_ = Eigen::VectorXd::Zero(nz);
    e_ = end_q_ = end_qd_ = prev_qdd_ = bzd_ = Eigen::VectorXd::Zero(model_->nq);
    history_ = false;
    stepped_ = false;
    tangents_held_ = false;
    held_ = false;
    ready_ = true;
  }

  const std::vector<int>& independent() const override { return z_idx_; }
  const Eigen::MatrixXd& last_independent_basis() const override { return R_; }
  double basis_age() const override { return basis_age_; }

  bool independent_tangents(Eigen::MatrixXd& M_bar, Eigen::MatrixXd& C_bar, Eigen::MatrixXd& K_bar) override {
    if (!stepped_) return false;
    // Those of the step that took R, when its first iteration projected them apart (once
    // asked for, every such step does: its Newton matrix is then their sum); else from R
    // and the tangents as they are.
    if (!tangents_held_) {
      tangents_wanted_ = true;
      project_tangents();
    }
    M_bar = Mbar_;
    C_bar = Cbar_;
    K_bar = Kbar_;
    return true;
  }

  bool conform_velocities(Data& d) override {
    if (!ready_) throw std::logic_error(model_->where() + ": matrix-R: initialize() first");
    step_dt_ = 0.0;
    save_start(d);
    for (size_t k = 0; k < z_idx_.size(); ++k) z_[static_cast<Eigen::Index>(k)] = d.q[z_idx_[k]];
    if (!positions(d, d.t, kExactMove)) {
      d.q = start_q_;
      d.qd = start_qd_;
      d.qdd = start_qdd_;
      return false;
    }
    // qd = R zd + s_v with R = G^-1 B^T: one solve of G qd = B^T zd.
    sys_.eval_time_terms(ctx(d, d.q, d.qd, d.t));
    bzd_.setZero(model_->nq);
    for (size_t k = 0; k < z_idx_.size(); ++k) bzd_[z_idx_[k]] = d.qd[z_idx_[k]];
    sys_.solve(bzd_.data(), d.qd.data());
    if (sys_.rheonomic()) {
      c_ = -sys_.phi_t;
      least_squares(c_, sv_);
      d.qd += sv_;
    }
    return true;
  }

  bool conform_to_independent(Data& d, Eigen::MatrixXd* R) override {
    if (!ready_) throw std::logic_error(model_->where() + ": matrix-R: initialize() first");
    step_dt_ = 0.0;
    save_start(d);
    for (size_t k = 0; k < z_idx_.size(); ++k) {
      const int i = z_idx_[k];
      const Eigen::Index j = static_cast<Eigen::Index>(k);
      z_[j] = d.q[i];
      zd_[j] = d.qd[i];
      zdd_[j] = d.qdd[i];
    }
    // Without R, G may stay the one at the start when the iterations moved q little: the
    // rates it gives leave Phi_q qd + Phi_t at O(moved |qd|), which one least-squares
    // correction takes to O(moved^2 |qd|) (an observer's correction of the car at 1 kHz,
    // started at q + R dz by Filter::move, moves q by 1e-8 to 1e-7: 1 factorization instead
    // of 2, its velocities on the constraints to 1e-11 of |qd|; the four-bar's corrections
    // at 5 ms move it up to 5e-6: 1e-8 of |qd|, ErrorEkf tests).
    double moved = 0.0;
    if (!positions(d, d.t, R ? kExactMove : kStaleMove, &moved)) {
      d.q = start_q_;
      d.qd = start_qd_;
      d.qdd = start_qdd_;
      return false;
    }
    if (!R) {
      rates(d, d.t);  // two solves instead of nz + 2 (an observer's correction of the car: 14 + 2)
      const double scale = position_scale(d.q);
      if (moved > kExactMove * scale && moved <= kStaleMove * scale) {
        correct_velocities(d, d.t);
        for (size_t k = 0; k < z_idx_.size(); ++k) d.qd[z_idx_[k]] = zd_[static_cast<Eigen::Index>(k)];
      }
      return true;
    }
    kinematics(d, d.t);
    held_ = false;  // (R_ is this state's now, not the trajectory's)
    *R = R_;
    return true;
  }

  StepReport step(Data& d, double dt) override {
    step_dt_ = dt;
    StepReport rep;
    if (!ready_) {
      rep.converged = false;
      rep.message = "matrix-R: initialize() first";
      return rep;
    }
    const Model& m = *model_;
    const int nz = static_cast<int>(z_idx_.size());
    const double t1 = d.t + dt, h2 = dt * dt / 4.0;
    const double w = history_weight(d, dt);
    save_start(d);
    for (int k = 0; k < nz; ++k) {
      const int i = z_idx_[static_cast<size_t>(k)];
      z_[k] = d.q[i];
      zd_[k] = d.qd[i];
      zdd_n_[k] = d.qdd[i];
    }
    // Trapezoidal rule on z from the predictor, in the correction ez (formulation.hpp:
    // the same rates without the cancellation of 4/dt^2 z).
    zpred_d_ = zd_ + dt * zdd_n_;
    z_ += dt * zd_ + 0.5 * dt * dt * zdd_n_;
    d.q += dt * d.qd + 0.5 * dt * dt * d.qdd;  // predictor for the dependent ones too
    // With history, the start extrapolates qdd (FormulationBase::history_weight).
    if (w > 0.0) {
      e_ = (h2 * w) * (d.qdd - prev_qdd_);
      d.q += e_;
      for (int k = 0; k < nz; ++k) ez_[k] = e_[z_idx_[static_cast<size_t>(k)]];
      z_ += ez_;
    } else {
      ez_.setZero();
    }
    const bool tangents = !m.forces.empty();
    // R, the tangents and T1 of an earlier step, held (IntegratorOptions::basis_interval):
    // the first iteration then takes the later ones' path.
    const bool hold = held_ && dt == held_dt_ && basis_age_ + dt < options_.basis_interval * (1.0 - 1e-9);
    factorizations_ = 0;
    int last_iteration = 1;
    double previous = std::numeric_limits<double>::infinity();
    for (int it = 1; it <= options_.max_iterations; ++it) {
      zd_ = zpred_d_ + (2.0 / dt) * ez_;
      zdd_ = zdd_n_ + (4.0 / (dt * dt)) * ez_;
      // The first iteration starts from the predictor and only needs a direction; the
      // ones after it start next to the solution (q - R dz) and must end exact.
      if (!positions(d, t1, it > 1 ? kExactMove : kDirectionOnly)) return fail(d, rep, it, "the position problem does not converge (singular configuration?)");
      // R (nz solves) at the first iteration, for T; the later ones need only qd, qdd, the
      // residual and the update, two solves and one each with G: R^T r = B G^-1 r and
      // R dz = G^-1 B^T dz (the car: 14 + 2 solves per iteration fall to 4). With R held,
      // the first takes that path too.
      const bool fresh = it == 1 && !hold;  // R taken at this iterate
      if (fresh)
        kinematics(d, t1);
      else
        rates(d, t1);
      const EvalContext x = ctx(d, d.q, d.qd, t1);
      sys_.eval_forces(x, tangents && fresh);
      // f = dt^2/4 R^T (M qdd - Q)
      r_ = -sys_.Q;
      sys_.mass_add(d.qdd.data(), r_.data());
      // (lazyProduct: coefficient loops; the general product kernels cost more than the
      // flops at these sizes.)
      if (fresh) {
        f_.noalias() = h2 * R_.transpose().lazyProduct(r_);
      } else {
        sys_.solve(r_.data(), r_.data());
        for (int k = 0; k < nz; ++k) f_[k] = h2 * r_[z_idx_[static_cast<size_t>(k)]];
      }
      // T = R^T (M + dt/2 C + dt^2/4 K) R, at the first iteration: the later ones move z
      // by O(update), and T with it (modified Newton; the ratio of updates stays ~1e-3).
      if (fresh && tangents_wanted_) {
        project_tangents();
        T1_ = Mbar_ + (dt / 2.0) * Cbar_ + h2 * Kbar_;
        tangents_held_ = true;
      } else if (fresh) {
        project(true, dt / 2.0, h2, T1_);
        tangents_held_ = false;
      }
      T_ = T1_;
      dz_ = f_;
      if (!solve_small(T_, dz_)) return fail(d, rep, it, "the tangent in the independent coordinates is singular");
      // The update, to first order in the dependent coordinates too: q(z - dz) = q - R dz
      // leaves the constraints violated by O(dz^2), so the next position problem starts
      // next to its solution.
      z_ -= dz_;
      ez_ -= dz_;
      if (fresh) {
        d.q.noalias() -= R_.lazyProduct(dz_);
      } else {
        scatter_independent(dz_);
        sys_.solve(bzd_.data(), bzd_.data());
        d.q -= bzd_;
      }
      last_iteration = it;
      rep.iterations = it;
      rep.residual = dz_.lpNorm<Eigen::Infinity>();
      if (!std::isfinite(rep.residual)) return fail(d, rep, it, "the iteration diverged (not finite)");
      const double z_scale = z_.lpNorm<Eigen::Infinity>(), zdd_scale = zdd_.lpNorm<Eigen::Infinity>();
      if (it == 1 ? converged_first(rep.residual, z_scale, zdd_scale, dt)
                  : (measure_contraction(rep.residual, previous, z_scale), converged(rep.residual, previous, z_scale, zdd_scale, dt)))
        break;
      if (it == options_.max_iterations) return fail(d, rep, it, "no convergence");
      previous = rep.residual;
    }
    // The last update applied to first order: q above, velocities and accelerations with
    // R and S of the last iterate (their change is O(dz), against O(dz / dt^2) in zdd).
    zd_ = zpred_d_ + (2.0 / dt) * ez_;
    zdd_ = zdd_n_ + (4.0 / (dt * dt)) * ez_;
    if (last_iteration == 1 && !hold) {
      d.qd.noalias() = R_.lazyProduct(zd_);
      if (sys_.rheonomic()) d.qd += sv_;
      d.qdd.noalias() = R_.lazyProduct(zdd_);
      d.qdd += s_;
    } else {
      rates(d, t1);  // (with G and the time terms of the last iterate: as R above)
    }
    // R of the last iterate leaves Phi_q qd + Phi_t at ~ update x |qd| at the updated
    // positions (up to 1e-7 on the five-bar at 2 ms: the stopping test accepts updates up
    // to tolerance / theta). Where that estimate exceeds 1e-13, one least-squares velocity
    // correction with the factorized G takes it to round-off, keeping zd.
    if (rep.residual * d.qd.lpNorm<Eigen::Infinity>() > 1e-13) correct_velocities(d, t1);
    d.t = t1;
    stepped_ = true;
    if (hold) {
      basis_age_ += dt;
    } else {
      held_ = options_.basis_interval > 0.0;
      held_dt_ = dt;
      basis_age_ = 0.0;
    }
    record_history(d, dt);
    advance_force_states(d, dt);
    rep.factorizations = factorizations_;
    return rep;
  }

 private:
  // M_bar, C_bar, K_bar = R^T (M, C, K) R at R_ and the force tangents as they are: the mass
  // part once and the force elements' blocks once each for C and K, where three passes of
  // M + c C + k K took the mass blocks thrice and the zero blocks too (callgrind, the car's
  // errorEKF: the products' instructions 57 % fewer; with the step's Newton matrix their
  // sum, 4 % fewer per filter step).
  void project_tangents() {
    project(true, 0.0, 0.0, Mbar_);
    if (model_->forces.empty()) {
      const int nz = static_cast<int>(z_idx_.size());
      Cbar_ = Kbar_ = Eigen::MatrixXd::Zero(nz, nz);
      return;
    }
    project(false, 1.0, 0.0, Cbar_);
    project(false, 0.0, 1.0, Kbar_);
  }
  // out = R^T W R, W = (M if mass) + cc C + ck K (System::tangent_add), through MR_.
  // (lazyProduct, as the step's T always took it: the general product measured 0.3 % fewer
  // instructions per filter step of the car, not worth every simulation's T rounding anew.)
  void project(bool mass, double cc, double ck, Eigen::MatrixXd& out) {
    for (Eigen::Index k = 0; k < R_.cols(); ++k) {
      MR_.col(k).setZero();
      sys_.tangent_add(mass, cc, ck, R_.col(k).data(), MR_.col(k).data());
    }
    out.noalias() = R_.transpose().lazyProduct(MR_);
  }

  // Phi(q, t) = 0 with q[z] = z, by Gauss-Newton on G = Phi_q^T Phi_q + B^T B factorized
  // at the starting point (the Jacobian kept from there: the iterations evaluate Phi
  // only). G and Phi_q are taken again at the solution when the iterations moved q by more
  // than `exact_beyond` of the positions' scale: kExactMove where kinematics() needs them
  // exactly (R = G^-1 B^T); kDirectionOnly in the Newton iteration on z, which only needs a
  // direction (R at the start is 1e-8 close). `moved_out`: how far they moved q (inf-norm,
  // summed).
  static constexpr double kExactMove = 1e-10, kDirectionOnly = std::numeric_limits<double>::infinity();
  // Up to this move (conform_to_independent without R) G from the start serves the rates,
  // with correct_velocities(): zd then moves, and Phi_q qd + Phi_t stays, at
  // O(moved^2 |qd|) (the constant depends on the constraints' curvature: the four-bar
  // keeps 1e-8 of |qd| at moves of 5e-6).
  static constexpr double kStaleMove = 1e-6;
  bool positions(Data& d, double t, double exact_beyond, double* moved_out = nullptr) {
    for (size_t k = 0; k < z_idx_.size(); ++k) d.q[z_idx_[k]] = z_[static_cast<Eigen::Index>(k)];
    int failed = -1;
    const EvalContext x = ctx(d, d.q, d.qd, t);
    sys_.eval_constraints(x, true);
    factor_g();
    ++factorizations_;
    if (!sys_.factorize(&failed)) return false;
    const double threshold = 1e-13 * position_scale(d.q);
    double moved = 0.0;  // how far the iterations moved q (inf-norm, summed)
    double previous = std::numeric_limits<double>::infinity();
    for (int it = 0;; ++it) {
      const double viol = sys_.phi.size() ? sys_.phi.lpNorm<Eigen::Infinity>() : 0.0;
      if (viol < threshold) break;
      if (it == 40 || !std::isfinite(viol)) return false;  // (a NaN in q shows in Phi)
      // The Jacobian kept from the start contracts by O(the move): a move of centimetres
      // (an observer's sigma point on a car) contracts slowly. Where an iteration gains
      // less than 10x, the Jacobian is taken again at the current q (full Gauss-Newton).
      if (viol > 0.1 * previous) {
        sys_.eval_constraints(ctx(d, d.q, d.qd, t), true);
        factor_g();
        ++factorizations_;
        if (!sys_.factorize(&failed)) return false;
      }
      previous = viol;
      least_squares(sys_.phi, dq_);  // (the update is minus it: signs are exact)
      d.q -= dq_;
      for (size_t k = 0; k < z_idx_.size(); ++k) d.q[z_idx_[k]] = z_[static_cast<Eigen::Index>(k)];
      sys_.eval_constraints(ctx(d, d.q, d.qd, t), false);
      moved += dq_.lpNorm<Eigen::Infinity>();
    }
    // G at the start stands for G at the solution to O(the move): below 1e-10 of the
    // positions' scale (a Newton iteration after the first moves q by O(dz^2)) its R and
    // velocities are as exact as those of a new factorization.
    if (moved_out) *moved_out = moved;
    if (moved <= exact_beyond * position_scale(d.q)) return true;
    sys_.eval_constraints(ctx(d, d.q, d.qd, t), true);
    factor_g();
    ++factorizations_;
    return sys_.factorize(&failed);
  }

  // Phi_q qd + Phi_t from O(moved |qd|) to O(moved^2 |qd|) by one least-squares correction
  // of qd with the factorized G and Phi_q at q: for velocities from a G taken O(moved) away
  // (round-off where G is the one at q); zd moves by O(moved^2 |qd|).
  void correct_velocities(Data& d, double t) {
    sys_.eval_constraints(ctx(d, d.q, d.qd, t), true);
    sys_.jac_times(d.qd.data(), c_.data());
    c_ = -(c_ + sys_.phi_t);
    least_squares(c_, e_);
    d.qd += e_;
  }

  // out = G^-1 Phi_q^T c with the factorized G: the least-squares x with Phi_q x = c and
  // B x = 0 (the Gauss-Newton step, and the velocity and acceleration terms).
  void least_squares(const Eigen::VectorXd& c, Eigen::VectorXd& out) {
    out.setZero();
    sys_.jac_transpose_add(c.data(), out.data());
    sys_.solve(out.data(), out.data());
  }

  void factor_g() {
    sys_.assemble(0.0, 0.0, 0.0, 1.0, nullptr);
    for (int i : z_idx_) sys_.add_diagonal(i, 1.0);
  }

  // bzd_ = B^T v: v on the independent coordinates, zero on the others.
  void scatter_independent(const Eigen::VectorXd& v) {
    bzd_.setZero(model_->nq);
    for (size_t k = 0; k < z_idx_.size(); ++k) bzd_[z_idx_[k]] = v[static_cast<Eigen::Index>(k)];
  }

  // qd = G^-1 (B^T zd - Phi_q^T Phi_t), qdd = G^-1 (B^T zdd - Phi_q^T (Phidot_q qd + Phi_tt)):
  // what kinematics() gives, without R (two solves with the factorized G).
  void rates(Data& d, double t) {
    const EvalContext x0 = ctx(d, d.q, d.qd, t);
    sys_.eval_time_terms(x0);
    scatter_independent(zd_);
    if (sys_.rheonomic()) {
      c_ = -sys_.phi_t;
      sys_.jac_transpose_add(c_.data(), bzd_.data());
    }
    sys_.solve(bzd_.data(), d.qd.data());
    const EvalContext x1 = ctx(d, d.q, d.qd, t);
    sys_.eval_jdot(x1);
    c_ = -(sys_.jdot + sys_.phi_tt);
    scatter_independent(zdd_);
    sys_.jac_transpose_add(c_.data(), bzd_.data());
    sys_.solve(bzd_.data(), d.qdd.data());
  }

  // R, qd = R zd + G^-1 Phi_q^T (-Phi_t), qdd = R zdd + G^-1 Phi_q^T (-(Phidot_q qd + Phi_tt)).
  void kinematics(Data& d, double t) {
    const EvalContext x0 = ctx(d, d.q, d.qd, t);
    sys_.eval_time_terms(x0);
    sys_.solve_units(z_idx_, R_.data());
    d.qd.noalias() = R_.lazyProduct(zd_);
    if (sys_.rheonomic()) {
      c_ = -sys_.phi_t;
      least_squares(c_, sv_);
      d.qd += sv_;
    }
    const EvalContext x1 = ctx(d, d.q, d.qd, t);
    sys_.eval_jdot(x1);
    c_ = -(sys_.jdot + sys_.phi_tt);
    least_squares(c_, s_);
    d.qdd.noalias() = R_.lazyProduct(zdd_);
    d.qdd += s_;
  }

  bool held_ = false;      // R_, T1_ and the tangents are a step's, to hold (basis_interval)
  double held_dt_ = 0.0;   // the dt of T1_
  double basis_age_ = 0.0;  // s from where R_ was taken to the end of the last step
  bool ready_ = false;
  bool stepped_ = false;  // a step evaluated the force tangents
  bool tangents_wanted_ = false;  // independent_tangents() was called: fresh steps project them
  bool tangents_held_ = false;    // Mbar_, Cbar_, Kbar_ are those of the step that took R_
  Eigen::MatrixXd Mbar_, Cbar_, Kbar_;
  int factorizations_ = 0;
  std::vector<int> z_idx_;
  Eigen::MatrixXd R_, MR_, T_, T1_;
  Eigen::VectorXd z_, zd_, zdd_, f_, dz_, e_;
  Eigen::VectorXd zdd_n_, zpred_d_, ez_;  // zdd at t_n, zd_n + dt zdd_n, correction of the predictor
  Eigen::VectorXd s_, sv_, c_;
  Eigen::VectorXd bzd_;  // conform_velocities: B^T zd
};

}  // namespace

std::unique_ptr<Integrator> make_matrix_r(std::shared_ptr<const Model> m, const IntegratorOptions& o) {
  return std::make_unique<MatrixR>(std::move(m), o);
}

}  // namespace twin::mbs
