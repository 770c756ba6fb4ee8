#pragma once
// What every filter of twin/observer shares: a multibody model in the matrix-R
// formulation as its process model, whose independent coordinates and velocities
// x = [z; zd] the filter estimates (the dependent ones follow through the position and
// velocity problems); the sensors it reads; prediction to a measurement's time in
// multibody steps; a correction that skips non-finite readings, gates outliers, applies
// the Joseph-form update and checks the covariance it leaves.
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
  mbs::IntegratorOptions integrator;  // the filters need Formulation::matrix_r
  double dt = 5e-3;  // s, the longest prediction step
  // Plant noise: white acceleration on each independent coordinate, spectral density in
  // (unit/s^2)^2 s (unit: rad or m). Over a prediction of h seconds it adds
  //   Q = q [h^3/3, h^2/2; h^2/2, h] (x) I.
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
};

class Filter {
 public:
  virtual ~Filter() = default;
  virtual std::string name() const = 0;  // "errorEKF", "UKF", "SSUKF"

  // Starts from d0 (assembled as the integrator's initialize() does), with the standard
  // deviations of the independent coordinates, velocities (and accelerations, with force
  // estimation): state_size() values, z first.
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

  const mbs::Data& estimate() const { return d_; }
  const Eigen::MatrixXd& covariance() const { return P_; }
  const std::vector<int>& independent() const { return integ_->independent(); }
  const std::vector<Sensor>& sensors() const { return sensors_; }
  const FilterCounts& counts() const { return counts_; }
  const std::string& last_problem() const { return problem_; }
  const FilterOptions& options() const { return options_; }
  int state_size() const { return order_ * nz_; }  // (after initialize())
  int independent_count() const { return nz_; }
  // With force estimation: the estimated generalized forces (nq; zero without).
  const Eigen::VectorXd& applied_force() const { return d_.applied_force; }

 protected:
  // Throws std::invalid_argument on a sensor that does not fit the model, or when the
  // formulation is not matrix-R.
  Filter(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o);
  // One prediction of h seconds: the estimate d_ and P_.
  virtual void propagate(double h) = 0;
  // The innovations' linearization at the current estimate: H (m x 2 nz) such that the
  // shared update applies (the EKF's Jacobian; the sigma-point filters' statistical
  // linearization), and the predicted readings yhat.
  virtual void linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) = 0;
  // One multibody step of d by h: the inputs at d.t + h set first; the step counted; a
  // step that fails is retried in halves (counts().retried).
  mbs::StepReport step(mbs::Data& d, double h);
  // Q over h seconds, added to P.
  void add_plant_noise(double h, Eigen::MatrixXd& P) const;
  // z and zd of a state.
  void read_x(const mbs::Data& d, Eigen::Ref<Eigen::VectorXd> x) const;
  // Moves d by dx in z and zd and makes it consistent; false when it does not assemble.
  // Its accelerations are then those of the kinematics (zdd kept): complete() gives it
  // those of the dynamics, which accelerometers read, when any sensor needs them.
  // With R given, it gets dq/dz at the moved state.
  bool move(mbs::Data& d, const Eigen::VectorXd& dx, Eigen::MatrixXd* R = nullptr);
  void complete(mbs::Data& d);
  // move(), and with force estimation d.applied_force += B^T R^T M R dzdd (B selects z,
  // R at the moved state): the force on the independent coordinates that holds their new
  // accelerations through the next steps (the random walk lives in the force, not in the
  // model). For a state that is stepped on or becomes the estimate; a state that is only
  // read takes move().
  bool shift(mbs::Data& d, const Eigen::VectorXd& dx);
  // initialize(): the estimate assembled and nz_ known, then P0 and the counts.
  void start(const mbs::Data& d0);
  void finish_start(const Eigen::VectorXd& sigma0);
  Eigen::VectorXd psd_;  // the plant noise density of each independent coordinate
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
  Eigen::MatrixXd shift_R_, shift_MR_;  // shift()'s dq/dz and M dq/dz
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
