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
    refine_r_ = refine_dx_ = proj_qd_ = proj_qdd_ = Eigen::VectorXd::Zero(model_->nq);
    refine_c_ = Eigen::VectorXd::Zero(model_->nc);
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
      // The step's factorization weighs the constraints as the projections do: it serves
      // them, refined against their matrix at the converged positions (project()).
      // (On a small, dense model a second sweep costs about what a factorization does:
      // after one, the next 8 steps factorize. After a failure, the next 64 do.)
      const bool reuse = reuse_holdoff_ == 0;
      if (reuse_holdoff_ > 0) --reuse_holdoff_;
      second_sweeps_ = false;
      if (!project(d, dt, alpha, alpha, reuse))
        reuse_holdoff_ = 64;
      else if (second_sweeps_)
        reuse_holdoff_ = sys_.dense() ? 8 : 0;
    } else {
      if (dt != alpha_proj_dt_) {
        fill_alpha(4.0 * kProjectionRatio / (dt * dt), alpha_proj_);
        alpha_proj_dt_ = dt;
      }
      project(d, dt, alpha, alpha_proj_, false);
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
  // the step's penalty (the multipliers), `weight` the projections'. With `reuse`, the
  // factorization of the step's last Newton matrix (same weight) serves first; false
  // when it did not (the matrix was factorized here after all).
  bool project(Data& d, double dt, const Eigen::VectorXd& alpha, const Eigen::VectorXd& weight, bool reuse) {
    const double h2 = dt * dt / 4.0;
    const EvalContext x = ctx(d, d.q, d.qd, d.t);
    sys_.eval_constraints(x, true);
    sys_.eval_time_terms(x);
    d.lambda += alpha.cwiseProduct(sys_.phi);  // the multipliers of the converged positions
    // The force tangents K and C only weigh the projection (its metric W = M + dt/2 C +
    // dt^2/4 K; any positive-definite W projects onto the same constraints): those of the
    // step's last tangent evaluation serve, and spare evaluating every force again.
    // Velocities: A qd* = W qd - dt^2/4 Phi_q^T alpha Phi_t; accelerations, with the
    // projected velocities: A qdd* = W qdd - dt^2/4 Phi_q^T alpha (Phidot_q qd* + Phi_tt).
    // With the reused factorization, refinement (refined()) must correct by less than
    // 1e-3 of what the Newton tolerance leaves in the rates, 2/dt and 4/dt^2 times
    // tolerance x scale (the car at 20 m/s: one sweep corrects its velocities by 5e-10 to
    // 6e-7 m/s and its accelerations by up to 1.4e-3 m/s^2; its tolerance, 1e-8 of 2.3 m,
    // leaves 4.6e-5 m/s and 0.09 m/s^2 in them).
    const double left = 1e-3 * options_.tolerance * update_scale(d.q);
    proj_qd_ = d.qd;
    proj_qdd_ = d.qdd;
    for (int attempt = reuse ? 0 : 1; attempt < 2; ++attempt) {
      const bool reused = attempt == 0;
      if (!reused) {
        // The projections need the leading matrix at the converged positions: with an
        // older Jacobian the projected velocities satisfy that one (error ~ update x
        // velocity).
        sys_.assemble(1.0, dt / 2.0, h2, h2, weight.data());
        int failed = -1;
        if (!sys_.factorize(&failed)) {  // keep the unprojected values
          d.qd = proj_qd_;
          d.qdd = proj_qdd_;
          return !reuse;
        }
        d.qd = proj_qd_;
        d.qdd = proj_qdd_;
      }
      tangent_times(proj_qd_.data(), dt, w_.data());
      tmp_c_ = -h2 * weight.cwiseProduct(sys_.phi_t);
      sys_.jac_transpose_add(tmp_c_.data(), w_.data());
      sys_.solve(w_.data(), d.qd.data());
      if (reused && !refined(w_, d.qd, dt, weight, 2.0 / dt * left)) continue;
      const EvalContext xv = ctx(d, d.q, d.qd, d.t);
      sys_.eval_jdot(xv);
      tangent_times(proj_qdd_.data(), dt, w_.data());
      tmp_c_ = -h2 * weight.cwiseProduct(sys_.jdot + sys_.phi_tt);
      sys_.jac_transpose_add(tmp_c_.data(), w_.data());
      sys_.solve(w_.data(), d.qdd.data());
      if (reused && !refined(w_, d.qdd, dt, weight, 4.0 / (dt * dt) * left)) continue;
      return reused || !reuse;
    }
    return false;
  }

  // One sweep of iterative refinement of A x = b, A = W + dt^2/4 Phi_q^T diag(weight)
  // Phi_q at the converged positions, with the factorization of the step's Newton matrix
  // (taken where it was factorized: the predictor, on a step that converges on it);
  // returns the correction's inf-norm. A sweep shrinks the error by about penalty_ratio
  // times the relative change of Phi_q between the two, which depends on the mechanism:
  // measured 4e-7 in most of the car's steps at 20 m/s, 0.7 in some;
  // the scooter's spinning rim points leave 8e-3 m/s to correct, the double pendulum at
  // tolerance 1e-12 does not contract at all.
  double refine(const Eigen::VectorXd& b, Eigen::VectorXd& x, double dt, const Eigen::VectorXd& weight) {
    const double h2 = dt * dt / 4.0;
    tangent_times(x.data(), dt, refine_r_.data());
    sys_.jac_times(x.data(), refine_c_.data());
    refine_c_ = h2 * weight.cwiseProduct(refine_c_);
    sys_.jac_transpose_add(refine_c_.data(), refine_r_.data());
    refine_r_ = b - refine_r_;
    sys_.solve(refine_r_.data(), refine_dx_.data());
    x += refine_dx_;
    return refine_dx_.lpNorm<Eigen::Infinity>();
  }
  // Refines x until a sweep corrects by less than `threshold`: after one sweep, or after a
  // second that also halved the correction (the error left is then at most about the
  // threshold). False otherwise: the caller factorizes.
  bool refined(const Eigen::VectorXd& b, Eigen::VectorXd& x, double dt, const Eigen::VectorXd& weight, double threshold) {
    const double first = refine(b, x, dt, weight);
    if (first < threshold) return true;
    const double second = refine(b, x, dt, weight);
    second_sweeps_ = true;
    return second < threshold && second < 0.5 * first;
  }
  bool second_sweeps_ = false;  // a projection of this step needed a second sweep
  int reuse_holdoff_ = 0;  // steps before the projections try the Newton factorization again
  Eigen::VectorXd proj_qd_, proj_qdd_;  // the unprojected rates
  Eigen::VectorXd refine_r_, refine_dx_, refine_c_;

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
