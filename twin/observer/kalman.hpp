#pragma once
// The measurement update every filter of twin/observer shares: innovation gating by
// Mahalanobis distance, the Kalman gain from the innovation covariance, the Joseph form
// of the covariance update, and the checks that the covariance stays a covariance.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <string>
#include <vector>

namespace twin::observer {

// The chi-square quantile of `probability` with `dof` degrees of freedom (gating
// thresholds, consistency bands).
double chi_square_quantile(double probability, int dof);

struct UpdateOutcome {
  int used = 0;          // measurements applied
  int gated = 0;         // rejected by the gate
  double nis = 0.0;      // nu^T S^-1 nu of the applied ones (chi-square with `used` dof)
  std::vector<double> innovation;  // per measurement given (gated ones too), in order
  std::vector<double> innovation_var;  // the diagonal of S = H P H^T + R
  std::vector<bool> accepted;
  void clear() {  // (keeps the vectors' storage)
    used = gated = 0;
    nis = 0.0;
    innovation.clear();
    innovation_var.clear();
    accepted.clear();
  }
};

// Corrects the error state dx (n, from zero) and P (n x n) with innovations nu (m),
// H (m x n) and independent noise variances r (m). Each measurement whose own NIS
// nu_i^2 / S_ii exceeds `gate` (0: no gate) is left out; the others update together:
//   K = P H^T S^-1,  dx = K nu,  P = (I - K H) P (I - K H)^T + K R K^T (Joseph form,
// which stays symmetric positive semi-definite under round-off where P - K H P does not).
// P is symmetrized after the update (the Joseph form is symmetric in exact arithmetic
// only). Returns false, with `why`, when S is not positive definite.
bool joseph_update(Eigen::MatrixXd& P, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                   const Eigen::VectorXd& nu, double gate, Eigen::VectorXd& dx, UpdateOutcome& out,
                   std::string* why);
// The matrices of one update, kept between calls: a filter updating every few
// microseconds would otherwise spend a third of its update in malloc and free.
struct JosephWorkspace {
  Eigen::MatrixXd PHt, Hk, PHtk, S, Kt, K, T, Pn, KR;
  Eigen::VectorXd nuk, rk, w;
  Eigen::LLT<Eigen::MatrixXd> llt;
  std::vector<Eigen::Index> keep;
};
bool joseph_update(Eigen::MatrixXd& P, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                   const Eigen::VectorXd& nu, double gate, Eigen::VectorXd& dx, UpdateOutcome& out,
                   std::string* why, JosephWorkspace& ws);

// Checks that P is symmetric (to 1e-12 of its largest entry) and positive definite (its
// Cholesky factorization succeeds); on failure `why` says which and by how much.
bool covariance_ok(const Eigen::MatrixXd& P, std::string* why);
// The same with the factorization's storage kept between calls.
bool covariance_ok(const Eigen::MatrixXd& P, std::string* why, Eigen::LLT<Eigen::MatrixXd>& llt);

}  // namespace twin::observer
