#pragma once
// Unscented Kalman filters over the independent coordinates and velocities x = [z; zd]
// of a matrix-R multibody model: each sigma point is a state of the model (its z and zd
// set, the dependent coordinates made to follow), propagated by one multibody step.
//  - UKF: the symmetric set of 2L + 1 points (Julier & Uhlmann 1997; scaled form of Wan
//    & van der Merwe with alpha = 1, beta = 2, kappa = 0: x +- sqrt(L) S e_i, S S^T = P);
//  - SSUKF: the spherical simplex of L + 2 points (Julier 2003), the fewest with the
//    same mean and covariance, at L + 2 multibody steps per prediction.
// The correction goes through the shared Joseph-form update with the statistical
// linearization H = Pxz^T P^-1 of the readings over the points.
#include "twin/observer/filter.hpp"

namespace twin::observer {

enum class SigmaPoints { symmetric, spherical_simplex };

// Unit sigma points (columns of U, L x N) and weights: x_i = mean + S U_i with S S^T = P
// have mean sum wm_i x_i and covariance sum wc_i (x_i - mean)(x_i - mean)^T equal to the
// given ones. spherical_simplex takes w0, the weight of the centre, in [0, 1).
void unit_sigma_points(SigmaPoints kind, int L, double w0, Eigen::MatrixXd& U, Eigen::VectorXd& wm, Eigen::VectorXd& wc);

class SigmaPointFilter final : public Filter {
 public:
  SigmaPointFilter(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors,
                   const FilterOptions& o, SigmaPoints kind, double w0 = 0.5);
  std::string name() const override { return kind_ == SigmaPoints::symmetric ? "UKF" : "SSUKF"; }
  int sigma_point_count() const { return static_cast<int>(U_.cols()); }

 private:
  void propagate(double h) override;
  void linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) override;
  // S with S S^T = P_ (Cholesky); throws std::runtime_error naming the time when P_ is
  // not positive definite (counted).
  Eigen::MatrixXd sqrt_covariance();
  void ensure_points();
  SigmaPoints kind_;
  double w0_;
  Eigen::MatrixXd U_, X_;
  Eigen::VectorXd wm_, wc_;
  std::vector<mbs::Data> points_;
};

}  // namespace twin::observer
