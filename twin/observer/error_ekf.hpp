#pragma once
// The errorEKF (Sanjurjo, Naya, Blanco-Claraco, Torres-Moreno, Gimenez-Fernandez,
// Nonlinear Dynamics 88, 2017): an extended Kalman filter whose state is the error of
// the independent coordinates and velocities of a matrix-R multibody model, x = [dz; dzd].
// The estimate itself is the model's state: each prediction is one multibody step from
// it; each correction adds the estimated error to z and zd, makes the dependent
// coordinates follow (the position and velocity problems) and resets x to zero. So the
// filter never linearizes the dynamics to propagate the mean, only the covariance:
//   F = [I, h I; 0, I],   Q = q [h^3/3, h^2/2; h^2/2, h] (x) I   (q: acceleration noise)
// over a prediction of h seconds.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/observer/kalman.hpp"
#include "twin/observer/sensor.hpp"

namespace twin::observer {

struct FilterOptions {
  mbs::IntegratorOptions integrator;  // the errorEKF needs Formulation::matrix_r
  double dt = 5e-3;  // s, the longest prediction step
  // Plant noise: white acceleration on each independent coordinate, spectral density in
  // (unit/s^2)^2 s (unit: rad or m).
  double acceleration_psd = 1.0;
  // Each measurement whose own NIS exceeds this is gated out (0: no gate);
  // chi_square_quantile(0.9999, 1) = 15.1 gates one in 10^4 good samples.
  double gate = 0.0;
};

struct FilterCounts {
  long steps = 0;         // multibody integrations
  long updates = 0;       // corrections applied
  long measurements = 0;  // measurements applied
  long gated = 0;         // measurements rejected by the gate
  long not_finite = 0;    // measurements skipped for a NaN or infinite value
  long failed = 0;        // corrections refused: S not positive definite, or the corrected state does not assemble
  long covariance_bad = 0;  // corrections after which P failed covariance_ok()
};

class ErrorEkf {
 public:
  // Throws std::invalid_argument on a sensor that does not fit the model, or when the
  // formulation is not matrix-R.
  ErrorEkf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o);

  // Starts from d0 (assembled as the integrator's initialize() does), with the standard
  // deviations of the independent coordinates and velocities (2 nz: z first).
  void initialize(const mbs::Data& d0, const Eigen::VectorXd& sigma0);
  // Predicts the estimate to time t in steps of at most options().dt. Throws
  // std::runtime_error with the integrator's message when a step fails.
  void predict_to(double t);
  // Corrects with measurements taken at the current time (Measurement::t is not read).
  // Non-finite values are skipped and counted; the rest may be gated.
  const UpdateOutcome& correct(const std::vector<Measurement>& ms);

  const mbs::Data& estimate() const { return d_; }
  const Eigen::MatrixXd& covariance() const { return P_; }
  const std::vector<int>& independent() const { return integ_->independent(); }
  const std::vector<Sensor>& sensors() const { return sensors_; }
  const FilterCounts& counts() const { return counts_; }
  const std::string& last_problem() const { return problem_; }
  const FilterOptions& options() const { return options_; }
  int state_size() const { return 2 * nz_; }

 private:
  void propagate_covariance(double h);
  // Rows of H for the given sensors at the current estimate (numerical, through the
  // position and velocity problems).
  void measurement_jacobian(const std::vector<int>& which, Eigen::MatrixXd& H);

  std::shared_ptr<const mbs::Model> model_;
  FilterOptions options_;
  std::unique_ptr<mbs::Integrator> integ_;
  std::vector<Sensor> sensors_;
  int nz_ = 0;
  mbs::Data d_, scratch_;
  Eigen::MatrixXd P_, R_;
  UpdateOutcome last_;
  FilterCounts counts_;
  std::string problem_;
};

}  // namespace twin::observer
