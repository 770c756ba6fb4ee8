// Shared pieces of the force elements: tables, the J^T f / J^T A J scatter, PointForce.
#include <algorithm>
#include <cmath>

#include "twin/mbs/forces.hpp"

namespace twin::mbs {

namespace {
// Index s of the segment [x_s, x_s+1] that holds u; the end segments extend outwards.
int segment(const std::vector<double>& x, double u) {
  const int n = static_cast<int>(x.size());
  const int s = static_cast<int>(std::upper_bound(x.begin(), x.end(), u) - x.begin()) - 1;
  return std::clamp(s, 0, n - 2);
}
}  // namespace

double Table::operator()(double u) const {
  const int s = segment(x, u);
  return y[s] + slope(u) * (u - x[s]);
}

double Table::slope(double u) const {
  const int s = segment(x, u);
  return (y[s + 1] - y[s]) / (x[s + 1] - x[s]);
}

double Table::integral(double a, double b) const {
  // Antiderivative from x_0: whole trapezoids up to the segment of u, then the partial
  // trapezoid from x_s to u (negative length below x_0, which extrapolates correctly).
  auto from_x0 = [this](double u) {
    const int s = segment(x, u);
    double sum = 0.0;
    for (int i = 0; i < s; ++i) sum += 0.5 * (x[i + 1] - x[i]) * (y[i] + y[i + 1]);
    return sum + 0.5 * (u - x[s]) * (y[s] + (*this)(u));
  };
  return from_x0(b) - from_x0(a);
}

void Table::validate(const std::string& what) const {
  if (x.size() != y.size())
    throw ModelError(what + ": table has " + std::to_string(x.size()) + " x values but " +
                     std::to_string(y.size()) + " y values");
  if (x.size() < 2) throw ModelError(what + ": table needs at least two points");
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]))
      throw ModelError(what + ": table point " + std::to_string(i) + " is not finite");
    if (i > 0 && !(x[i] > x[i - 1]))
      throw ModelError(what + ": table x must be strictly increasing (point " +
                       std::to_string(i) + ")");
  }
}

void add_jt(const LocalExpr& e, const Vec3& f, double* Q) { e.add_gradient(f, Q); }

void add_jt_a_j(const LocalExpr& e, const Mat3& A, int cols, double* M) {
  const int d = e.dim;
  for (const auto& ti : e.terms) {
    for (const auto& tj : e.terms) {
      double* m = M + ti.col * cols + tj.col;
      if (ti.scalar && tj.scalar) {
        // Body-fixed points are sums of s_k x_k: each block is s_i s_j A (a spring between
        // two chassis and knuckle locations has 8 x 8 of them).
        const double s = ti.s * tj.s;
        for (int r = 0; r < d; ++r)
          for (int c = 0; c < d; ++c) m[r * cols + c] += s * A(r, c);
        continue;
      }
      const Mat3 B = ti.coeff.transpose() * A * tj.coeff;
      for (int r = 0; r < d; ++r)
        for (int c = 0; c < d; ++c) m[r * cols + c] += B(r, c);
    }
  }
}

Vec3 initial_value(const ModelBuilder& b, const VecExpr& e) {
  Vec3 v = e.constant;
  for (const auto& t : e.terms)
    v += t.coeff * (t.is_vector ? b.vector(VectorId{t.index}).direction
                                : b.point(PointId{t.index}).position);
  return v;
}

PointForce::PointForce(LocalExpr point) : point_(std::move(point)) {}

void PointForce::evaluate(const EvalContext& x, double* Q, double* K, double* C) const {
  const Vec3 r = point_.value(x.q);
  const Vec3 v = point_.rate(x.qd);
  Mat3 dF_dr, dF_dv;
  const Vec3 F = force(x.t, r, v, K ? &dF_dr : nullptr, C ? &dF_dv : nullptr);
  add_jt(point_, F, Q);
  if (K) add_jt_a_j(point_, -dF_dr, cols(), K);
  if (C) add_jt_a_j(point_, -dF_dv, cols(), C);
}

}  // namespace twin::mbs
