#pragma once
// Time integration of a Model: three formulations behind one interface.
//  - ali3p:   index-3 augmented Lagrangian, trapezoidal rule, Newton-Raphson, with
//             mass-damping-stiffness orthogonal projections of velocities and
//             accelerations (Bayo & Ledesma 1996; Cuadrado, Cardenal, Morer, Bayo 2000).
//  - matrixr: independent coordinates z, q' = R z', trapezoidal rule on z.
//  - penalty: dependent coordinates, constraints as stiff springs, no multipliers.
// The leading matrix is sparse: CHOLMOD orders it and analyses its pattern once per
// integrator, and each step factorizes it (LDL^T) over that pattern; small models use a
// dense Cholesky instead (LinearSolverKind, twin/mbs/linear_solvers.hpp).
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"

namespace twin::mbs {

enum class Formulation { ali3p, matrix_r, penalty };
Formulation parse_formulation(const std::string& s);  // "ali3p" | "matrixr" | "penalty"
std::string to_string(Formulation f);

// automatic: dense below dense_below coordinates, else sparse. sparse: CHOLMOD's ordering
// and symbolic analysis, the numeric factorization replayed over them (entry by entry or
// in dense blocks, linear_solvers.hpp); cholmod: CHOLMOD's numeric factorization as well;
// dense: Cholesky on the full matrix.
enum class LinearSolverKind { automatic, sparse, cholmod, dense };

struct IntegratorOptions {
  Formulation formulation = Formulation::ali3p;
  double alpha = 0.0;         // uniform penalty factor; 0: per row from M and |Phi_q row| (formulation.hpp)
  double tolerance = 1e-10;   // Newton stop on the update (ALI3-P: FormulationBase::scaled_update)
  double acceleration_tolerance = 1e-6;  // matrix-R, penalty: 4/dt^2 update / max(1, |qdd|)
  int max_iterations = 25;    // per step
  double penalty_xi = 1.0;    // penalty formulation: damping ratio
  double penalty_omega = 10.0;  // penalty formulation: natural frequency, rad/s
  LinearSolverKind solver = LinearSolverKind::automatic;
  int dense_below = 17;       // automatic: dense Cholesky below this many coordinates
  bool full_newton = false;   // refactorize at every iteration (default: modified Newton)
  double penalty_ratio = 1e6;  // ALI3-P, alpha = 0: dt^2/4 alpha |Phi_q row|^2 / M, M the mean of M's diagonal
  // Matrix-R: R (nz solves), the force elements' tangents and the Newton matrix
  // T = R^T (M + dt/2 C + dt^2/4 K) R, taken at a step's first iterate, are held over the
  // next steps of the same dt for this long, s (modified Newton across steps: the
  // residuals, the updates and the rates stay exact, through G). 0: taken every step.
  // For an integrator that steps one trajectory (an errorEKF's estimate), not one that
  // jumps between states.
  double basis_interval = 0.0;
};
IntegratorOptions options_from(const SolverSettings& s);

struct StepReport {
  bool converged = true;
  int iterations = 0;      // Newton iterations of this step
  int factorizations = 0;  // numeric factorizations of the leading matrix in this step
  bool stagnated = false;  // ALI3-P: accepted when the update stalled within 100 x tolerance
  double residual = 0.0;   // last coordinate update (inf-norm)
  std::string message;     // why it failed: time, iterations, residual
};

// Thrown by initialize() when positions do not assemble or the leading matrix is
// singular; the message names the worst constraint or the coordinate.
class KinematicsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  const Model& model() const { return *model_; }
  const IntegratorOptions& options() const { return options_; }
  // Makes d consistent at d.t: assembles positions (keeping the model's given
  // coordinates), projects velocities (keeping given velocities), solves accelerations.
  virtual void initialize(Data& d) = 0;
  // What the last initialize() could not do, for the caller to show (empty: nothing):
  // given initial velocities that the constraints do not allow are left violating them
  // (the steps' projections make them consistent), and this names the constraint and
  // the given velocity that moved most.
  const std::string& initial_warning() const { return initial_warning_; }
  // Advances d by dt. On failure d is restored to the start of the step and the report
  // says why, so the caller can shrink the step and go on. Does not allocate.
  virtual StepReport step(Data& d, double dt) = 0;
  // Name of the linear solver in use ("sparse", "cholmod" or "dense").
  virtual std::string solver_name() const = 0;

  // The consistent state nearest d, for observers whose state is in dependent
  // coordinates (a sigma point off the constraints): positions by damped Gauss-Newton
  // from d.q holding no coordinate, velocities the M-closest to d.qd, accelerations of the
  // dynamics. False when the positions do not assemble (d then left as it was).
  virtual bool project(Data& d) = 0;
  // For observers whose state is the independent coordinates (matrix-R after
  // initialize(); empty for the other formulations, which have none).
  virtual const std::vector<int>& independent() const;
  // Makes d consistent with its independent coordinates, velocities and accelerations
  // d.q[z], d.qd[z], d.qdd[z] (an observer's correction wrote them): the dependent
  // coordinates by the position problem from d.q, qd = R zd + s_v, qdd = R zdd + s. With
  // R given, writes R = dq/dz (nq x nz) there (without, qd and qdd come from two solves
  // instead of nz + 2, and last_independent_basis() stays as it was). False when the
  // position problem does not converge (d is then left as it was). Matrix-R only: the
  // others throw std::logic_error.
  virtual bool conform_to_independent(Data& d, Eigen::MatrixXd* R);
  // d is the state the last step left, moved a little since (an observer's correction):
  // the next step from d keeps that step's history (the extrapolated start of its Newton
  // iteration and the contraction it measured) as if d had not moved. Without, a step
  // after every correction starts cold (the car's errorEKF: 3 iterations per step instead
  // of 2). Nothing happens when d is not at the last step's end time.
  virtual void keep_history(const Data& d);
  // conform_to_independent for the coordinates and velocities only, without R and the
  // accelerations (one solve for qd instead of nz for R): what a sensor of velocities at
  // a nearby state needs. Leaves last_independent_basis() as it was.
  virtual bool conform_velocities(Data& d);
  // R = dq/dz of the last position and velocity problems this integrator solved: at the
  // first Newton iterate of the last step (the later ones need only qd and qdd, two solves
  // instead of nz; R there is within the step's Newton updates of R at its end), or of
  // the step that took it when R is held (IntegratorOptions::basis_interval, basis_age()),
  // or at the state of the last conform_to_independent() that asked for R. Empty before
  // any.
  virtual const Eigen::MatrixXd& last_independent_basis() const;
  // How long before the end of the last step R and the force tangents were taken, s: 0 when
  // that step took them (IntegratorOptions::basis_interval).
  virtual double basis_age() const { return 0.0; }
  // The accelerations (and multipliers) of the equations of motion at d.q, d.qd, d.t:
  // what an accelerometer reads at a state an observer made up (a sigma point, a
  // perturbed state), whose d.qdd came from the kinematics. d must be consistent.
  virtual void solve_dynamics(Data& d) = 0;
  // The mass, damping and stiffness of the equations of motion in the independent
  // coordinates, M_bar = R^T M R, C_bar = R^T C R, K_bar = R^T K R (nz x nz), with the
  // force elements' tangents C = -dQ/dqd, K = -dQ/dq as the last step's Newton iteration
  // took them (at its first iterate, symmetric parts; with R held, the step that took R)
  // and R of its last iterate: the
  // linearization an errorEKF's transition needs (the derivatives of R and of the
  // constraint forces left out). False before any step, and for formulations without
  // independent coordinates.
  virtual bool independent_tangents(Eigen::MatrixXd& M_bar, Eigen::MatrixXd& C_bar, Eigen::MatrixXd& K_bar);

 protected:
  Integrator(std::shared_ptr<const Model> m, IntegratorOptions o)
      : model_(std::move(m)), options_(o) {}
  std::shared_ptr<const Model> model_;
  IntegratorOptions options_;
  std::string initial_warning_;
};

std::unique_ptr<Integrator> make_integrator(std::shared_ptr<const Model> model,
                                            const IntegratorOptions& options);

}  // namespace twin::mbs
