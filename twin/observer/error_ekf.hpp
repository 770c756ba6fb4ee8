#pragma once
// The errorEKF (Sanjurjo, Naya, Blanco-Claraco, Torres-Moreno, Gimenez-Fernandez,
// Nonlinear Dynamics 88, 2017): an extended Kalman filter whose state is the error of
// the independent coordinates and velocities of a matrix-R multibody model, x = [dz; dzd].
// The estimate itself is the model's state: each prediction is one multibody step from
// it; each correction adds the estimated error to z and zd, makes the dependent
// coordinates follow and resets x to zero. So the filter never linearizes the dynamics
// to propagate the mean, only the covariance, with F = [I, h I; 0, I] over h seconds
// (or, FilterOptions::transition, the trapezoidal rule's Jacobian on the model's mass,
// damping and stiffness in z).
#include "twin/observer/filter.hpp"

namespace twin::observer {

class ErrorEkf : public Filter {
 public:
  // hold_basis: the estimate's steps hold R and the Newton matrix as long as the tangent
  // transition holds F (IntegratorOptions::basis_interval = transition_interval); the EKF
  // forms, whose probes step other states, do not.
  ErrorEkf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o,
           bool hold_basis = true);
  std::string name() const override { return "errorEKF"; }

 protected:
  void propagate(double h) override;
  void linearize(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat) override;
  void acceleration_rows(const std::vector<int>& which, Eigen::MatrixXd& H, Eigen::VectorXd& yhat);
  // The tangent F from the model's tangents (FilterOptions::Transition::tangent), as S_
  // (and Ma0x_, Ma0v_ for the accelerometers' rows); false when the integrator has none yet.
  bool tangent_transition(double h);
  // The estimate is stepped, and only it: its step's history carries over the correction.
  void corrected() override { integ_->keep_history(d_); }
  const Eigen::MatrixXd* estimate_basis() const override { return R_.cols() == nz_ ? &R_ : nullptr; }
  bool tangent_F_ = false;
  double tangent_age_ = 0.0, tangent_h_ = 0.0;  // s of prediction since F_ was taken, and its h
  Eigen::MatrixXd Mb_, Cb_, Kb_, Ma0x_, Ma0v_;  // M^-1 K, M^-1 C (the tangent transition's)
  bool basis_fresh_ = false;  // the integrator's last R is the estimate's (set by a step of d_)
  mbs::Data scratch_;
  Eigen::MatrixXd R_, V_, F_, Ft_;  // F_: the constant-velocity F (without the tangent transition)
  Eigen::MatrixXd S_, SP_;  // the tangent F's part [sx, sv] (tangent_transition), and a product with it
  Eigen::VectorXd hq_, hqd_, hqdd_;
};

// The extended Kalman filters on x = [z; zd] with the dynamics linearized, sharing the
// errorEKF's measurement Jacobian:
//  - discrete (EKF): F = dx(t + h)/dx(t) of the multibody step itself, by forward
//    differences (2 nz + 1 steps per prediction);
//  - continuous-discrete (CD-EKF, the seed's form): A = [0, I; dzdd/dz, dzdd/dzd] of the
//    equations of motion at the start of the step (central differences, 4 nz solutions
//    of the dynamics), and dP/dt = A P + P A^T + Qc integrated over the step (RK4, A
//    held), Qc = diag(0, q I); the mean by one multibody step.
// Without force estimation (refused).
class Ekf final : public ErrorEkf {
 public:
  enum class Form { discrete, continuous_discrete };
  Ekf(std::shared_ptr<const mbs::Model> model, const std::vector<SensorSpec>& sensors, const FilterOptions& o, Form form);
  std::string name() const override { return form_ == Form::discrete ? "EKF" : "CD-EKF"; }

 private:
  void propagate(double h) override;
  // The discrete form steps its probes after the estimate: the integrator's history is the
  // last probe's, not the estimate's.
  void corrected() override {
    if (form_ == Form::continuous_discrete) ErrorEkf::corrected();
  }
  Form form_;
  mbs::Data base_, probe_;
  Eigen::MatrixXd Fd_, A_;
};

}  // namespace twin::observer
