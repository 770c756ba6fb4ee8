#include "twin/mbs/vec_expr.hpp"

namespace twin::mbs {

VecExpr VecExpr::point(PointId p) {
  VecExpr e;
  e.terms.push_back({false, p.index, Mat3::Identity()});
  return e;
}

VecExpr VecExpr::vector(VectorId u) {
  VecExpr e;
  e.terms.push_back({true, u.index, Mat3::Identity()});
  return e;
}

VecExpr VecExpr::fixed(const Vec3& v) {
  VecExpr e;
  e.constant = v;
  return e;
}

VecExpr VecExpr::diff(PointId to, PointId from) {
  VecExpr e = point(to);
  e.terms.push_back({false, from.index, -Mat3::Identity()});
  return e;
}

VecExpr VecExpr::diff(const VecExpr& to, const VecExpr& from) {
  VecExpr e = to;
  e.add(from, -Mat3::Identity());
  return e;
}

VecExpr& VecExpr::add(const VecExpr& other, const Mat3& coeff) {
  for (const auto& t : other.terms) terms.push_back({t.is_vector, t.index, coeff * t.coeff});
  constant += coeff * other.constant;
  return *this;
}

VecExpr& VecExpr::scale(double s) {
  for (auto& t : terms) t.coeff *= s;
  constant *= s;
  return *this;
}

}  // namespace twin::mbs
