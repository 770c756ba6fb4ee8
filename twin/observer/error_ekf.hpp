#pragma once
// The errorEKF (Sanjurjo, Naya, Blanco-Claraco, Torres-Moreno, Gimenez-Fernandez,
// Nonlinear Dynamics 88, 2017): an extended Kalman filter whose state is the error of
// the independent coordinates and velocities of a matrix-R multibody model, x = [dz; dzd].
// The estimate itself is the model's state: each prediction is one multibody step from
// it; each correction adds the estimated error to z and zd, makes the dependent
// coordinates follow and resets x to zero. So the filter never linearizes the dynamics
// to propagate the mean, only the covariance, with F = [I, h I; 0, I] over h seconds.
#include "twin/observer/filter.hpp"

namespace twin::observer {

class ErrorEkf final : public Filter {
 public:
  ErrorEkf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o);
  std::string name() const override { return "errorEKF"; }

 private:
  void propagate(double h) override;
  void linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) override;
  void acceleration_rows(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat);
  mbs::Data scratch_;
  Eigen::MatrixXd R_, V_, F_, Ft_;
  Eigen::VectorXd hq_, hqd_, hqdd_;
};

}  // namespace twin::observer
