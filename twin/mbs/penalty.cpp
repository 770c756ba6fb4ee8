// Penalty formulation in dependent coordinates, no multipliers (Bayo, Garcia de Jalon,
// Serna 1988): the constraints act as a stiff, critically damped second-order system,
//   M qdd + Phi_q^T alpha (Phidd + 2 xi omega Phid + omega^2 Phi) = Q,
// integrated with the trapezoidal rule and Newton-Raphson. Tangent:
//   M + dt/2 C + dt^2/4 K + (1 + dt xi omega + dt^2 omega^2 / 4) Phi_q^T alpha Phi_q.
#include <algorithm>
#include <cmath>
#include <limits>

#include "twin/mbs/formulation.hpp"

namespace twin::mbs {

namespace {

class Penalty final : public FormulationBase {
 public:
  Penalty(std::shared_ptr<const Model> m, const IntegratorOptions& o) : FormulationBase(std::move(m), o) {
    name_ = "penalty";
    v_ = Eigen::VectorXd::Zero(model_->nc);
    alpha_ = Eigen::VectorXd::Zero(model_->nc);  // sized here: step() must not allocate
  }

  // alpha |Phi_q row|^2 = f M with f = 1e8 at dt >= 1 ms, growing as 1 ms / dt up to 1e9
  // at dt <= 0.1 ms. The violation, and the gap to the other formulations, fall as 1/f:
  // on the five-bar after 1 s the gap to ALI3-P for f = 1e8 / 1e9 / 1e10 is 2.7 / 2.4 /
  // 4.1e-6 at dt = 0.1 ms, 1.0 / 0.64 / 0.62e-6 at 20 us, 1.3 / 0.92 / 0.88e-6 at 10 us
  // (above 1e9 the constraint forces grow as alpha times the round-off in qdd). At long
  // steps a large f diverges: a free body with a massless angle coordinate at dt = 10 ms
  // runs with f = 2e8 and fails its first step with 4e8.
  static double penalty_factor(double dt) { return 1e8 * std::clamp(1e-3 / dt, 1.0, 10.0); }

  StepReport step(Data& d, double dt) override {
    step_dt_ = dt;
    const Model& m = *model_;
    StepReport rep;
    if (dt != alpha_dt_) {
      fill_alpha(penalty_factor(dt), alpha_);
      alpha_dt_ = dt;
    }
    const Eigen::VectorXd& alpha = alpha_;
    const double xi = options_.penalty_xi, om = options_.penalty_omega;
    const double h2 = dt * dt / 4.0;
    const double t1 = d.t + dt;
    begin_trapezoidal_step(d, dt);
    const double tol = options_.tolerance * position_scale(d.q);
    const double acc_tol = options_.acceleration_tolerance * std::max(1.0, start_qdd_.lpNorm<Eigen::Infinity>());
    const bool tangents = !m.forces.empty();
    bool refactor = true;  // modified Newton, as in ALI3-P
    double previous = std::numeric_limits<double>::infinity();
    for (int it = 1; it <= options_.max_iterations; ++it) {
      trapezoidal_rates(d, dt);
      const EvalContext x = ctx(d, d.q, d.qd, t1);
      sys_.eval_constraints(x, true);
      sys_.eval_time_terms(x);
      sys_.eval_jdot(x);
      sys_.eval_forces(x, tangents && refactor);
      // v = Phidd + 2 xi omega Phid + omega^2 Phi
      sys_.jac_times(d.qdd.data(), v_.data());
      v_ += sys_.jdot + sys_.phi_tt;
      sys_.jac_times(d.qd.data(), sys_.jdot.data());  // jdot reused as scratch: Phi_q qd
      v_ += 2.0 * xi * om * (sys_.jdot + sys_.phi_t) + om * om * sys_.phi;
      v_ = alpha.cwiseProduct(v_);
      r_ = -sys_.Q;
      sys_.mass_add(d.qdd.data(), r_.data());
      sys_.jac_transpose_add(v_.data(), r_.data());
      r_ *= -h2;
      if (refactor) {
        sys_.assemble(1.0, dt / 2.0, h2, 1.0 + dt * xi * om + h2 * om * om, alpha.data());
        int failed = -1;
        if (!sys_.factorize(&failed)) return fail(d, rep, it, "the leading matrix is not positive definite");
        ++rep.factorizations;
      }
      sys_.solve(r_.data(), dq_.data());
      correct(d, dq_);
      rep.iterations = it;
      rep.residual = dq_.lpNorm<Eigen::Infinity>();
      if (!std::isfinite(rep.residual)) return fail(d, rep, it, "the iteration diverged (not finite)");
      // On the update itself, not on the error estimate of converged(): the penalty
      // forces amplify what is left (the free body's spin drifted 2.6e-6 rad/s in 1 s).
      if (rep.residual < tol && 4.0 / (dt * dt) * rep.residual < acc_tol) break;
      if (it == options_.max_iterations) return fail(d, rep, it, "no convergence");
      refactor = options_.full_newton || rep.residual > 0.2 * previous;
      previous = rep.residual;
    }
    d.t = t1;
    trapezoidal_rates(d, dt);
    advance_force_states(d, dt);
    return rep;
  }

 private:
  Eigen::VectorXd v_;
  Eigen::VectorXd alpha_;  // per row, for alpha_dt_
  double alpha_dt_ = -1.0;
};

}  // namespace

std::unique_ptr<Integrator> make_penalty(std::shared_ptr<const Model> m, const IntegratorOptions& o) {
  return std::make_unique<Penalty>(std::move(m), o);
}

}  // namespace twin::mbs
