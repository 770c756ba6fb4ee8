#pragma once
// What every filter of twin/observer shares: a multibody model in the matrix-R
// formulation as its process model, whose independent coordinates and velocities
// x = [z; zd] the filter estimates (the dependent ones follow through the position and
// velocity problems); the sensors it reads; prediction to a measurement's time in
// multibody steps; a correction that skips non-finite readings, gates outliers, applies
// the Joseph-form update and checks the covariance it leaves.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/observer/kalman.hpp"
#include "twin/observer/sensor.hpp"

namespace twin::observer {

struct FilterOptions {
  mbs::IntegratorOptions integrator;  // the filters need Formulation::matrix_r
  double dt = 5e-3;  // s, the longest prediction step
  // Plant noise: white acceleration on each independent coordinate, spectral density in
  // (unit/s^2)^2 s (unit: rad or m). Over a prediction of h seconds it adds
  //   Q = q [h^3/3, h^2/2; h^2/2, h] (x) I.
  double acceleration_psd = 1.0;
  // Each measurement whose own NIS exceeds this is gated out (0: no gate);
  // chi_square_quantile(0.9999, 1) = 15.1 gates one in 10^4 good samples.
  double gate = 0.0;
};

struct FilterCounts {
  long steps = 0;         // multibody integrations (every sigma point's)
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
  // deviations of the independent coordinates and velocities (2 nz: z first).
  void initialize(const mbs::Data& d0, const Eigen::VectorXd& sigma0);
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
  int state_size() const { return 2 * nz_; }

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
  // Q over h seconds, added to P.
  void add_plant_noise(double h, Eigen::MatrixXd& P) const;
  // z and zd of a state.
  void read_x(const mbs::Data& d, Eigen::Ref<Eigen::VectorXd> x) const;
  // Moves d by dx in z and zd and makes it consistent; false when it does not assemble.
  bool move(mbs::Data& d, const Eigen::VectorXd& dx);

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
  mbs::Data saved_;
};

enum class FilterKind { error_ekf, ukf, ssukf };
FilterKind parse_filter_kind(const std::string& s);  // "errorekf" | "ukf" | "ssukf"
std::unique_ptr<Filter> make_filter(FilterKind kind, std::shared_ptr<const mbs::Model> model,
                                    const std::vector<SensorSpec>& sensors, const FilterOptions& o);

}  // namespace twin::observer
