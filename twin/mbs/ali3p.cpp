// Index-3 augmented Lagrangian formulation with mass-damping-stiffness orthogonal
// projections (ALI3-P), trapezoidal rule, Newton-Raphson.
//
// Dynamics at t+dt, with the trapezoidal rule qd = 2/dt q + qhd, qdd = 4/dt^2 q + qhdd:
//   f(q) = dt^2/4 (M qdd + Phi_q^T (alpha Phi + lambda) - Q) = 0
//   lambda <- lambda + alpha Phi at every iteration,
// tangent A = M + dt/2 C + dt^2/4 (Phi_q^T alpha Phi_q + K). After convergence the
// velocities and accelerations are projected onto the constraint manifold with the same
// factorization:  A qd* = W qd - dt^2/4 Phi_q^T alpha Phi_t,
//                 A qdd* = W qdd - dt^2/4 Phi_q^T alpha (Phidot_q qd* + Phi_tt),
// W = M + dt/2 C + dt^2/4 K (Cuadrado, Cardenal, Morer, Bayo, Multibody System Dynamics
// 4, 2000; Bayo & Ledesma, Nonlinear Dynamics 9, 1996).
#include <algorithm>
#include <cmath>
#include <limits>

#include "twin/mbs/formulation.hpp"

namespace twin::mbs {

namespace {

class Ali3p final : public FormulationBase {
 public:
  Ali3p(std::shared_ptr<const Model> m, const IntegratorOptions& o) : FormulationBase(std::move(m), o) {
    name_ = "ALI3-P";
    tmp_c_ = Eigen::VectorXd::Zero(model_->nc);
    alpha_ = alpha_proj_ = Eigen::VectorXd::Zero(model_->nc);  // sized here: step() must not allocate
  }

  StepReport step(Data& d, double dt) override {
    step_dt_ = dt;
    const Model& m = *model_;
    StepReport rep;
    if (dt != alpha_dt_) {
      fill_step_alpha(dt, alpha_);
      alpha_dt_ = dt;
    }
    const Eigen::VectorXd& alpha = alpha_;
    const double h2 = dt * dt / 4.0;
    const double t1 = d.t + dt;
    begin_trapezoidal_step(d, dt);
    const double tol = options_.tolerance;
    const bool tangents = !m.forces.empty();
    // Modified Newton: the leading matrix factorized at the first iteration serves the
    // following ones, and is factorized again when the updates stall or grow (ratio
    // above 0.8), or shrink by less than 0.2 per iteration and would need more than 3
    // more iterations at that rate to reach the tolerance. (Refactorizing at every ratio
    // above 0.2 refactorized the car at every step: with its rim vectors the reused
    // matrix is turned by the predictor's error, and the updates shrink by 0.3 to 0.7 for
    // an iteration or two, then by 0.03.)
    bool refactor = true;
    double previous = std::numeric_limits<double>::infinity();
    int reused = 0;  // updates on the current factorization after its first
    for (int it = 1; it <= options_.max_iterations; ++it) {
      trapezoidal_rates(d, dt);
      const EvalContext x = ctx(d, d.q, d.qd, t1);
      sys_.eval_constraints(x, true);
      sys_.eval_forces(x, tangents && refactor);
      // lambda_{i+1} = lambda_i + alpha Phi(q_{i+1}), with Phi at the updated positions.
      if (it > 1) d.lambda += alpha.cwiseProduct(sys_.phi);
      // r = -f = -dt^2/4 (M qdd + Phi_q^T (alpha Phi + lambda) - Q)
      r_ = -sys_.Q;
      sys_.mass_add(d.qdd.data(), r_.data());
      tmp_c_ = alpha.cwiseProduct(sys_.phi) + d.lambda;
      sys_.jac_transpose_add(tmp_c_.data(), r_.data());
      r_ *= -h2;
      const bool fresh = refactor;
      if (refactor) {
        sys_.assemble(1.0, dt / 2.0, h2, h2, alpha.data());
        int failed = -1;
        if (!sys_.factorize(&failed)) return fail(d, rep, it, "the leading matrix is not positive definite");
        ++rep.factorizations;
      }
      sys_.solve(r_.data(), dq_.data());
      correct(d, dq_);
      rep.iterations = it;
      rep.residual = dq_.lpNorm<Eigen::Infinity>();
      if (!std::isfinite(rep.residual)) return fail(d, rep, it, "the iteration diverged (not finite)");
      const double update = scaled_update(dq_, d.q);
      // On the update only: the projections then make velocities and accelerations
      // consistent. (An acceleration test, 4/dt^2 dq, stalls at singular positions, where
      // the update stagnates near 1e-11.) After a fresh factorization Newton converges
      // fast and the update bounds the error; on a reused matrix the iteration contracts
      // linearly, by theta per iteration, and leaves theta / (1 - theta) x update
      // (Hairer & Wanner, Solving ODEs II, sec. IV.8).
      // The first update on a reused matrix is measured against the predictor's
      // correction, a different error: its ratio says little about the contraction that
      // follows, so it counts as at least the ratio measured on the last step.
      double theta = update / previous;
      if (!fresh && reused == 0) theta = std::max(theta, carried_theta_);
      if (!fresh && reused > 0) carried_theta_ = std::min(theta, 0.99);
      if (!fresh) ++reused;
      if (update < tol && (fresh || (theta < 1.0 && theta / (1.0 - theta) * update < tol))) break;
      // Near a singular position the multiplier iteration contracts ever more slowly
      // (the smallest singular value of Phi_q vanishes there) and the update stalls just
      // above the tolerance: accept it when it shrinks by less than 0.7 per iteration
      // within 100 x tolerance, on a fresh matrix (on a reused one the next factorization
      // decides). Not when it grows: that is a poor tangent, not a stall (the 1/10 car
      // with full Newton alternated between two updates and was accepted at 80 x
      // tolerance at almost every step, 7 mm off the converged path after 5 s).
      if (fresh && update < 100.0 * tol && update > 0.7 * previous && update < previous) {
        rep.stagnated = true;
        break;
      }
      if (it == options_.max_iterations) return fail(d, rep, it, "no convergence");
      const bool slow = theta > 0.2 && std::log(tol / update) < 3.0 * std::log(theta);
      refactor = options_.full_newton || theta > 0.8 || slow;
      if (refactor) reused = 0;
      previous = update;
    }
    d.t = t1;
    trapezoidal_rates(d, dt);
    if (options_.alpha > 0.0 || options_.penalty_ratio >= kProjectionRatio) {
      project(d, dt, alpha, alpha);
    } else {
      if (dt != alpha_proj_dt_) {
        fill_alpha(4.0 * kProjectionRatio / (dt * dt), alpha_proj_);
        alpha_proj_dt_ = dt;
      }
      project(d, dt, alpha, alpha_proj_);
    }
    advance_force_states(d, dt);
    return rep;
  }

 private:
  // The projections weigh the constraints at least 1e6 x M: with the step's lower
  // penalty_ratio they would leave ratio^-1 of the velocity violation (1.4e-6 against
  // 1.4e-9 for the car at 1e3). They factorize their own matrix anyway.
  static constexpr double kProjectionRatio = 1e6;
  // Mass-damping-stiffness orthogonal projections at the converged positions; `alpha`
  // the step's penalty (the multipliers), `weight` the projections'.
  void project(Data& d, double dt, const Eigen::VectorXd& alpha, const Eigen::VectorXd& weight) {
    const double h2 = dt * dt / 4.0;
    const EvalContext x = ctx(d, d.q, d.qd, d.t);
    sys_.eval_constraints(x, true);
    sys_.eval_time_terms(x);
    d.lambda += alpha.cwiseProduct(sys_.phi);  // the multipliers of the converged positions
    // The projections need the leading matrix at the converged positions: with an older
    // Jacobian the projected velocities satisfy that one (error ~ update x velocity). The
    // force tangents K and C only weigh the projection (its metric W = M + dt/2 C +
    // dt^2/4 K; any positive-definite W projects onto the same constraints): those of the
    // step's last tangent evaluation serve, and spare evaluating every force again.
    sys_.assemble(1.0, dt / 2.0, h2, h2, weight.data());
    int failed = -1;
    if (!sys_.factorize(&failed)) return;  // keep the unprojected values
    // Velocities: A qd* = W qd - dt^2/4 Phi_q^T alpha Phi_t.
    tangent_times(d.qd.data(), dt, w_.data());
    tmp_c_ = -h2 * weight.cwiseProduct(sys_.phi_t);
    sys_.jac_transpose_add(tmp_c_.data(), w_.data());
    sys_.solve(w_.data(), d.qd.data());
    // Accelerations, with the projected velocities.
    const EvalContext xv = ctx(d, d.q, d.qd, d.t);
    sys_.eval_jdot(xv);
    tangent_times(d.qdd.data(), dt, w_.data());
    tmp_c_ = -h2 * weight.cwiseProduct(sys_.jdot + sys_.phi_tt);
    sys_.jac_transpose_add(tmp_c_.data(), w_.data());
    sys_.solve(w_.data(), d.qdd.data());
  }

  Eigen::VectorXd tmp_c_;
  Eigen::VectorXd alpha_;  // per row, for alpha_dt_
  double alpha_dt_ = -1.0;
  // The ratio of two consecutive updates on a reused matrix, last measured (0: none yet).
  double carried_theta_ = 0.0;
  Eigen::VectorXd alpha_proj_;  // the projections' penalty, for alpha_proj_dt_
  double alpha_proj_dt_ = -1.0;
};

}  // namespace

std::unique_ptr<Integrator> make_ali3p(std::shared_ptr<const Model> m, const IntegratorOptions& o) {
  return std::make_unique<Ali3p>(std::move(m), o);
}

}  // namespace twin::mbs
