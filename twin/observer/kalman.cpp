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
  JosephWorkspace ws;
  return joseph_update(P, H, r, nu, gate, dx, out, why, ws);
}

bool joseph_update(Eigen::MatrixXd& P, const Eigen::MatrixXd& H, const Eigen::VectorXd& r,
                   const Eigen::VectorXd& nu, double gate, Eigen::VectorXd& dx, UpdateOutcome& out,
                   std::string* why, JosephWorkspace& ws) {
  const Eigen::Index n = P.rows(), m = H.rows();
  out.clear();
  dx.setZero(n);
  if (m == 0) return true;
  ws.PHt.noalias() = P * H.transpose();
  ws.keep.clear();
  for (Eigen::Index i = 0; i < m; ++i) {
    const double s = H.row(i).dot(ws.PHt.col(i)) + r[i];
    const double nis = nu[i] * nu[i] / s;
    const bool ok = gate <= 0.0 || nis <= gate;
    out.innovation.push_back(nu[i]);
    out.innovation_var.push_back(s);
    out.accepted.push_back(ok);
    if (ok)
      ws.keep.push_back(i);
    else
      ++out.gated;
  }
  const Eigen::Index k = static_cast<Eigen::Index>(ws.keep.size());
  if (k == 0) return true;
  // The kept rows (all of them, mostly: then no copies).
  const bool all = k == m;
  if (!all) {
    ws.Hk.resize(k, n);
    ws.PHtk.resize(n, k);
    ws.nuk.resize(k);
    ws.rk.resize(k);
    for (Eigen::Index a = 0; a < k; ++a) {
      const Eigen::Index i = ws.keep[static_cast<size_t>(a)];
      ws.Hk.row(a) = H.row(i);
      ws.PHtk.col(a) = ws.PHt.col(i);
      ws.nuk[a] = nu[i];
      ws.rk[a] = r[i];
    }
  }
  const Eigen::MatrixXd& Hk = all ? H : ws.Hk;
  const Eigen::MatrixXd& PHtk = all ? ws.PHt : ws.PHtk;
  const Eigen::VectorXd& nuk = all ? nu : ws.nuk;
  const Eigen::VectorXd& rk = all ? r : ws.rk;
  ws.S.noalias() = Hk * PHtk;
  ws.S.diagonal() += rk;
  ws.llt.compute(ws.S);
  if (ws.llt.info() != Eigen::Success) {
    if (why) *why = "the innovation covariance H P H^T + R is not positive definite";
    return false;
  }
  ws.Kt = PHtk.transpose();
  ws.llt.solveInPlace(ws.Kt);  // S^-1 H P
  ws.K = ws.Kt.transpose();   // P H^T S^-1
  dx.noalias() = ws.K * nuk;
  ws.w = nuk;
  ws.llt.solveInPlace(ws.w);
  out.nis = nuk.dot(ws.w);
  out.used = static_cast<int>(k);
  // Joseph: (I - K H) P (I - K H)^T + K R K^T, in products of n x k factors only (no n x n
  // x n one: the car's 28 states and 6 IMU rows, 14 k multiplications instead of 53 k):
  //   A = (I - K H) P = P - K (P H^T)^T,  then  A (I - K H)^T + K R K^T = A - (A H^T - K R) K^T.
  // The same expression, evaluated in another order: no use of K's optimality.
  ws.T = P;
  ws.T.noalias() -= ws.K * PHtk.transpose();
  ws.KR.noalias() = ws.T * Hk.transpose();
  ws.KR.noalias() -= ws.K * rk.asDiagonal();
  ws.Pn = ws.T;
  ws.Pn.noalias() -= ws.KR * ws.K.transpose();
  P.noalias() = 0.5 * (ws.Pn + ws.Pn.transpose());
  return true;
}

bool covariance_ok(const Eigen::MatrixXd& P, std::string* why) {
  Eigen::LLT<Eigen::MatrixXd> llt;
  return covariance_ok(P, why, llt);
}

bool covariance_ok(const Eigen::MatrixXd& P, std::string* why, Eigen::LLT<Eigen::MatrixXd>& llt) {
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
  llt.compute(P);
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
