#pragma once
// What every filter of twin/observer shares: a multibody model as its process model, in
// one of two forms of state:
//  - matrix-R (all filters): the independent coordinates and velocities x = [z; zd]; the
//    dependent ones follow through the position and velocity problems;
//  - penalty (UKF, SSUKF): all the coordinates and velocities x = [q; qd], propagated by
//    the penalty formulation (constraints as stiff springs, no independent coordinates
//    in the step), each sigma point projected onto the constraints first.
// Also: the sensors it reads; prediction to a measurement's time in multibody steps; a
// correction that skips non-finite readings, gates outliers, applies the Joseph-form
// update and checks the covariance it leaves.
#include <Eigen/Core>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/observer/kalman.hpp"
#include "twin/observer/sensor.hpp"

namespace twin::observer {

// Sets the model inputs (Data::input_value, input_rate, input_accel: by-wire steer,
// throttle, brake, ...) of a state for time t; called before every multibody step with the
// step's end time, and at initialize().
using InputFunction = std::function<void(double t, mbs::Data& d)>;

struct FilterOptions {
  // Formulation::matrix_r (every filter), or penalty (the UKF and SSUKF: the state in
  // dependent coordinates).
  mbs::IntegratorOptions integrator;
  double dt = 5e-3;  // s, the longest prediction step
  // Where the filter's multibody steps stop their Newton iteration (IntegratorOptions
  // tolerance and acceleration_tolerance, replacing the model file's): on the position
  // update, over max(1, |q|), and on the accelerations' 4/dt^2 x update, over
  // max(1, |qdd|). A simulation's 1e-10 and 1e-6 hold accelerations to a millionth, far
  // below what any filter's plant noise admits (the five-bar's acceleration_psd 1 is
  // 14 rad/s^2 per 5 ms step); every correction moves the state by more than the looser
  // stop leaves. The car's errorEKF: 3.4 Newton iterations per step at 1e-10 and 1e-6,
  // 2.0 at these, and every chassis RMSE the same to 5 digits (docs/observers.md); the
  // discrete EKF, whose F differences steps by 1e-5, the same to 5 digits on the five-bar's
  // encoders and gyroscopes.
  double step_tolerance = 1e-8;
  double step_acceleration_tolerance = 1e-3;
  // Plant noise: white acceleration on each independent coordinate, spectral density in
  // (unit/s^2)^2 s (unit: rad or m). Over a prediction of h seconds it adds
  //   Q = q [h^3/3, h^2/2; h^2/2, h] (x) I.
  // In dependent coordinates the same noise, carried by R = dq/dz of the model's
  // independent coordinates at the estimate: Q_q = diag(R, R) Q diag(R, R)^T (and P0 so).
  double acceleration_psd = 1.0;
  // The same for named independent coordinates (the rest take acceleration_psd): a car's
  // attitude wanders less than its position, in other units.
  std::map<std::string, double> acceleration_psd_of;
  // Each measurement whose own NIS exceeds this is gated out (0: no gate);
  // chi_square_quantile(0.9999, 1) = 15.1 gates one in 10^4 good samples.
  double gate = 0.0;
  // Force estimation: the independent accelerations join the state, x = [z; zd; zdd],
  // as a random walk (white jerk of spectral density force_psd, (unit/s^3)^2 s); each
  // correction of zdd becomes a generalized force on the independent coordinates,
  // M_bar dzdd with M_bar = R^T M R, added to the model's forces from then on
  // (Data::applied_force: the estimate of what the model's forces miss). Accelerometers
  // then read the estimated accelerations instead of the model's dynamics.
  bool force_estimation = false;
  double force_psd = 1e3;
  // The errorEKF's transition F: constant velocity, [I, hI; 0, I] (Sanjurjo et al. 2017:
  // the multibody step carries the dynamics of the mean, F only the covariance), or the
  // trapezoidal rule's own Jacobian on the model's mass, damping and stiffness in the
  // independent coordinates (Integrator::independent_tangents), for models whose stiff
  // force elements (tires, suspension) couple coordinates that the sensors see apart.
  enum class Transition { constant_velocity, tangent } transition = Transition::constant_velocity;
  // The tangent transition's M_bar, C_bar, K_bar are taken again once F is this old (s of
  // prediction), F held in between (0: every step). Where the tires' and springs'
  // tangents move on the vehicle's time scales only, not the step's: the car on its flat
  // J-turn at 1 ms with 5 ms, its chassis RMSE within 0.5 % and the filter 15 % cheaper.
  // Not over contacts that switch: the scooter's tyres over the step edges, whose
  // stiffness jumps within a step, with 5 ms: vertical velocity RMSE 0.0086 -> 4.6 m/s
  // (docs/observers.md).
  double transition_interval = 0.0;
  // The model inputs over time (empty: none, or the model has no inputs).
  InputFunction inputs;
};

struct FilterCounts {
  long steps = 0;         // multibody integrations (every sigma point's)
  long retried = 0;       // steps that failed and were retried in halves
  long updates = 0;       // corrections applied
  long measurements = 0;  // measurements applied
  long gated = 0;         // measurements rejected by the gate
  long not_finite = 0;    // measurements skipped for a NaN or infinite value
  long failed = 0;        // corrections refused: S not positive definite, or the corrected state does not assemble
  long covariance_bad = 0;  // corrections after which P failed covariance_ok()
  long deferred = 0;      // corrections whose dependent coordinates waited for a read (Filter::estimate())
};

class Filter {
 public:
  virtual ~Filter() = default;
  virtual std::string name() const = 0;  // "errorEKF", "UKF", "SSUKF"

  // Starts from d0 (assembled as the integrator's initialize() does), with the standard
  // deviations of the independent coordinates, velocities (and accelerations, with force
  // estimation): order x independent_count() values, z first (in dependent coordinates too:
  // the uncertainty lies along the constraints, P0 = diag(R, R) diag(sigma0^2) diag(R, R)^T).
  void initialize(const mbs::Data& d0, const Eigen::VectorXd& sigma0);
  // The same with one standard deviation per block, for every independent coordinate
  // alike (sigma_zdd read with force estimation only).
  void initialize(const mbs::Data& d0, double sigma_z, double sigma_zd, double sigma_zdd);
  // Predicts the estimate to time t in steps of at most options().dt. Throws
  // std::runtime_error with the integrator's message when a step fails.
  void predict_to(double t);
  // Corrects with measurements taken at the current time (Measurement::t is not read).
  // Non-finite values are skipped and counted; the rest may be gated. A measurement of a
  // sensor the filter does not have throws std::invalid_argument.
  const UpdateOutcome& correct(const std::vector<Measurement>& ms);

  // The estimate: every coordinate and velocity consistent with the constraints. After a
  // small correction of the errorEKF the dependent ones are moved to first order only
  // (the next step needs z and zd alone, and solves the position problem anyway): the
  // first read after it solves the position and velocity problems on a copy (the filter's
  // course does not depend on whether or how often it is read).
  // (Not thread-safe: the first read after a correction writes the cache and uses the
  // filter's integrator. The reference is valid until the next predict_to() or correct().)
  // A corrected state that does not assemble reads as the estimate before the correction,
  // which the next predict_to() or correct() refuses (counts().failed, last_problem()).
  const mbs::Data& estimate() const { return deferred_ ? consistent_estimate() : d_; }
  // The estimate's time, without making it consistent.
  double time() const { return d_.t; }
  const Eigen::MatrixXd& covariance() const { return P_; }
  // The coordinates whose values and rates make the state: the independent ones
  // (matrix-R), or all of them (penalty).
  const std::vector<int>& state_coordinates() const { return coords_; }
  // The model's independent coordinates (matrix-R's z; in dependent coordinates those of
  // R, which carries the plant noise and the initial uncertainty).
  const std::vector<int>& independent() const { return basis_coords_; }
  bool dependent_coordinates() const { return dependent_; }
  const std::vector<Sensor>& sensors() const { return sensors_; }
  const FilterCounts& counts() const { return counts_; }
  const std::string& last_problem() const { return problem_; }
  const FilterOptions& options() const { return options_; }
  int state_size() const { return order_ * nz_; }  // (after initialize())
  int state_coordinate_count() const { return nz_; }
  int independent_count() const { return static_cast<int>(basis_coords_.size()); }
  // With force estimation: the estimated generalized forces (nq; zero without).
  const Eigen::VectorXd& applied_force() const { return d_.applied_force; }
  bool force_estimation() const { return order_ == 3; }
  const mbs::Model& model() const { return *model_; }

  // Standard deviations at the estimate of every coordinate and velocity (nq each): the
  // state's covariance carried by T = dq/dx, diag(T P T^T). Matrix-R: positions through
  // R = dq/dz, velocities through R on zd (their first-order dependence on the positions,
  // V dz, left out); dependent coordinates: P's own diagonal.
  void coordinate_std(Eigen::VectorXd& q_std, Eigen::VectorXd& qd_std);
  // Standard deviations of f(estimate) (m values), J P J^T with J by forward differences of
  // f along the state's directions (each column of R on q and on qd: 2n + 1 evaluations). The estimate is not
  // changed; f must not keep the perturbed states.
  std::vector<double> std_of(const std::function<std::vector<double>(const mbs::Data&)>& f);

 protected:
  // Throws std::invalid_argument on a sensor that does not fit the model, or on a
  // formulation the filter does not run on (penalty: only where dependent_ok).
  Filter(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o,
         bool dependent_ok = false);
  // One prediction of h seconds: the estimate d_ and P_.
  virtual void propagate(double h) = 0;
  // The innovations' linearization at the current estimate: H (m x 2 nz) such that the
  // shared update applies (the EKF's Jacobian; the sigma-point filters' statistical
  // linearization), and the predicted readings yhat.
  virtual void linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) = 0;
  // After a correction moved the estimate d_: a filter that steps d_ itself (the errorEKF)
  // lets the integrator keep the last step's history (Integrator::keep_history).
  virtual void corrected() {}
  // dq/dz at the estimate d_ when the filter has it from linearize() (the errorEKF's R_),
  // for the corrected state's start (move()); nullptr otherwise.
  virtual const Eigen::MatrixXd* estimate_basis() const { return nullptr; }
  // One multibody step of d by h: the inputs at d.t + h set first; the step counted; a
  // step that fails is retried in halves (counts().retried).
  mbs::StepReport step(mbs::Data& d, double h);
  // Q over h seconds, added to P (in dependent coordinates with R at the estimate d_).
  void add_plant_noise(double h, Eigen::MatrixXd& P);
  // z and zd of a state (q and qd in dependent coordinates).
  void read_x(const mbs::Data& d, Eigen::Ref<Eigen::VectorXd> x) const;
  // Moves d by dx in z and zd and makes it consistent; false when it does not assemble.
  // (In dependent coordinates: q and qd moved, then projected onto the constraints,
  // Integrator::project.)
  // Its accelerations are then those of the kinematics (zdd kept): complete() gives it
  // those of the dynamics, which accelerometers read, when any sensor needs them.
  // With R given, it gets dq/dz at the moved state. With `start`, dq/dz at d (nq x nz),
  // the dependent coordinates start from q + start dz: their position problem then begins
  // O(dz^2) off the constraints instead of O(dz), and ends in one iteration where it took
  // several (a correction of the car at 1 kHz: 1 factorization of G instead of 2 to 3).
  bool move(mbs::Data& d, const Eigen::VectorXd& dx, Eigen::MatrixXd* R = nullptr, const Eigen::MatrixXd* start = nullptr);
  // The errorEKF's estimate after a correction, where the filter defers consistency
  // (defer_consistency_): z and zd moved exactly, the dependent coordinates and velocities
  // by start dz and start dzd, when start dz is at most kDeferMove (m or rad) in every
  // coordinate (off the constraints by O(dz^2); an absolute bound: a car's position and
  // wheel spins grow without bound, a scale of |q| would grow with them). False, d
  // untouched, otherwise.
  static constexpr double kDeferMove = 1e-3;
  bool move_first_order(mbs::Data& d, const Eigen::VectorXd& dx, const Eigen::MatrixXd* start);
  // x += delta off the state's coordinates (their entries of delta zeroed): a first-order
  // move of the dependent coordinates or velocities.
  void add_dependent(Eigen::VectorXd& delta, Eigen::VectorXd& x) const;
  // The state's own coordinates, velocities (and accelerations) moved by dx, exactly.
  void move_state(mbs::Data& d, const Eigen::VectorXd& dx) const;
  // The filter steps d_ itself from z and zd alone and takes no other state from it: its
  // corrections may leave the dependent coordinates to first order (estimate()).
  bool defer_consistency_ = false;
  void complete(mbs::Data& d);
  // move(), and with force estimation d.applied_force += B^T R^T M R dzdd (B selects z,
  // R at the moved state): the force on the independent coordinates that holds their new
  // accelerations through the next steps (the random walk lives in the force, not in the
  // model). For a state that is stepped on or becomes the estimate; a state that is only
  // read takes move().
  bool shift(mbs::Data& d, const Eigen::VectorXd& dx, const Eigen::MatrixXd* start = nullptr);
  // initialize(): the estimate assembled and nz_ known, then P0 and the counts.
  void start(const mbs::Data& d0);
  void finish_start(const Eigen::VectorXd& sigma0);
  Eigen::VectorXd psd_;  // the plant noise density of each independent coordinate
  // The constraint violation given to P in dependent coordinates, m or rad (and per s),
  // at the start and with every step's Q, along the directions the constraints forbid
  // (add_violation): P = diag(R, R) P_z diag(R, R)^T alone is singular there, and the
  // sigma points need its Cholesky factor. 1e-5, below the penalty
  // step's own gap to the constraints at 5 ms (4.7e-4 m on the five-bar); 1e-6 left the
  // SSUKF's P indefinite to round-off 0.09 s into the five-bar's gyroscope scenario, and
  // the results do not move between 1e-6 and 1e-4.
  static constexpr double kViolationSigma = 1e-5;
  bool dependent_ = false;
  std::vector<int> coords_, basis_coords_;
  // Dependent coordinates: R = dq/dz at a state (nq x nz) from the matrix-R integrator.
  const Eigen::MatrixXd& tangent_basis(const mbs::Data& d);
  void add_violation(const Eigen::MatrixXd& R, Eigen::MatrixXd& P);
  // dq/dx_k for the state's coordinates (R at the estimate; identity columns in dependent
  // coordinates), for coordinate_std and std_of.
  const Eigen::MatrixXd& state_directions();
  Eigen::MatrixXd directions_;
  mbs::Data std_scratch_;
  bool reads_accelerations_ = false;  // some sensor is an accelerometer
  int order_ = 2;  // state blocks: z, zd (and zdd with force estimation)

  std::shared_ptr<const mbs::Model> model_;
  FilterOptions options_;
  std::unique_ptr<mbs::Integrator> integ_;
  std::vector<Sensor> sensors_;
  int nz_ = 0;
  mbs::Data d_;
  Eigen::MatrixXd P_;
  FilterCounts counts_;
  std::string problem_;

 private:
  UpdateOutcome last_;
  // correct()'s work, kept between calls (no allocations once the sizes are seen).
  std::vector<int> which_;
  std::vector<double> values_;
  Eigen::MatrixXd H_, P_next_;
  Eigen::VectorXd yhat_, nu_, r_, dx_;
  JosephWorkspace joseph_;
  mbs::Data saved_;
  // A correction left d_'s dependent coordinates to first order (move_first_order); view_
  // is d_ made consistent, when view_valid_.
  bool deferred_ = false;
  long deferred_used_ = 0;  // the measurements of that correction
  mutable bool view_valid_ = false;
  mutable bool view_failed_ = false;  // view_ is saved_: d_ did not assemble
  mutable mbs::Data view_;
  const mbs::Data& consistent_estimate() const;
  // d_ consistent before it is read as the estimate's own state (a correction at the time
  // of a deferred one).
  void settle();
  // The deferred correction's state does not assemble: back to the state and covariance
  // before it, counted as a refused correction.
  void refuse_deferred();
  Eigen::VectorXd start_dv_;
  Eigen::MatrixXd shift_R_, shift_MR_;  // shift()'s dq/dz and M dq/dz
  Eigen::VectorXd start_dq_;            // move()'s first-order start
  std::unique_ptr<mbs::Integrator> basis_integ_;  // dependent coordinates: matrix-R, for R
  mbs::Data basis_scratch_;
  Eigen::MatrixXd basis_R_, noise_W_;
};

// One multibody step of d by h with the inputs set for its end time. A step whose Newton
// iteration fails (a brake pad that sticks, a tire coming to rest: forces that switch
// within the step, a wheel over a step edge) is retried as two halves, down to
// h / 2^max_halvings, as twinctl
// simulate does. Counts the integrations and the retries.
mbs::StepReport step_with_retries(mbs::Integrator& integ, mbs::Data& d, double h, const InputFunction& inputs, long& steps,
                                  long& retries, int max_halvings = 6);

enum class FilterKind { error_ekf, ekf, cd_ekf, ukf, ssukf };
FilterKind parse_filter_kind(const std::string& s);  // "errorekf" | "ekf" | "cdekf" | "ukf" | "ssukf"
std::unique_ptr<Filter> make_filter(FilterKind kind, std::shared_ptr<const mbs::Model> model,
                                    const std::vector<SensorSpec>& sensors, const FilterOptions& o);

}  // namespace twin::observer
