#include "twin/observer/kalman.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <sstream>

namespace twin::observer {

double chi_square_quantile(double probability, int dof) {
  return boost::math::quantile(boost::math::chi_squared_distribution<double>(dof), probability);
}

bool joseph_update(Eigen::MatrixXd& P, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                   const Eigen::VectorXd& nu, double gate, Eigen::VectorXd& dx, UpdateOutcome& out,
                   std::string* why) {
  const Eigen::Index n = P.rows(), m = H.rows();
  out = UpdateOutcome{};
  dx = Eigen::VectorXd::Zero(n);
  if (m == 0) return true;
  const Eigen::MatrixXd PHt = P * H.transpose();
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < m; ++i) {
    const double s = H.row(i).dot(PHt.col(i)) + r[i];
    const double nis = nu[i] * nu[i] / s;
    const bool ok = gate <= 0.0 || nis <= gate;
    out.innovation.push_back(nu[i]);
    out.innovation_var.push_back(s);
    out.accepted.push_back(ok);
    if (ok)
      keep.push_back(i);
    else
      ++out.gated;
  }
  const Eigen::Index k = static_cast<Eigen::Index>(keep.size());
  if (k == 0) return true;
  Eigen::MatrixXd Hk(k, n), PHtk(n, k);
  Eigen::VectorXd nuk(k), rk(k);
  for (Eigen::Index a = 0; a < k; ++a) {
    Hk.row(a) = H.row(keep[static_cast<size_t>(a)]);
    PHtk.col(a) = PHt.col(keep[static_cast<size_t>(a)]);
    nuk[a] = nu[keep[static_cast<size_t>(a)]];
    rk[a] = r[keep[static_cast<size_t>(a)]];
  }
  Eigen::MatrixXd S = Hk * PHtk;
  S.diagonal() += rk;
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) {
    if (why) *why = "the innovation covariance H P H^T + R is not positive definite";
    return false;
  }
  const Eigen::MatrixXd K = llt.solve(PHtk.transpose()).transpose();  // P H^T S^-1
  dx = K * nuk;
  out.nis = nuk.dot(llt.solve(nuk));
  out.used = static_cast<int>(k);
  Eigen::MatrixXd IKH = -K * Hk;
  IKH.diagonal().array() += 1.0;
  Eigen::MatrixXd Pn = IKH * P * IKH.transpose();
  Pn.noalias() += K * rk.asDiagonal() * K.transpose();
  P = 0.5 * (Pn + Pn.transpose());
  return true;
}

bool covariance_ok(const Eigen::MatrixXd& P, std::string* why) {
  const double scale = P.cwiseAbs().maxCoeff();
  const double asym = (P - P.transpose()).cwiseAbs().maxCoeff();
  if (!std::isfinite(scale) || !(asym <= 1e-12 * scale)) {
    if (why) {
      std::ostringstream os;
      os << "the covariance is not symmetric (largest |P - P^T| " << asym << " of " << scale << ")";
      *why = os.str();
    }
    return false;
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(P);
  if (llt.info() != Eigen::Success) {
    if (why) {
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P, Eigen::EigenvaluesOnly);
      std::ostringstream os;
      os << "the covariance is not positive definite (smallest eigenvalue " << es.eigenvalues()[0] << ")";
      *why = os.str();
    }
    return false;
  }
  return true;
}

}  // namespace twin::observer
