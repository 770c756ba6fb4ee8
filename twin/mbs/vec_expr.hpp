#pragma once
// Linear expressions of natural coordinates: the building block of every constraint and
// force. A VecExpr is sum_k C_k x_k + c0, where x_k is a point or a unit vector (its D
// coordinates in q, or a constant when it is fixed) and C_k a constant D x D matrix. A
// point difference (pj - pi), a unit vector, a body-fixed material point
// (pi + c1 (pj - pi) + c2 R90 (pj - pi)) and a fixed direction are all VecExprs, so one
// implementation of dot, cross and triple products serves all joints.
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <vector>

namespace twin::mbs {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Identifies a basic point or unit vector in a ModelBuilder (index into its list).
struct PointId {
  int index = -1;
};
struct VectorId {
  int index = -1;
};
// A scalar coordinate (a relative angle or distance, or any natural coordinate).
struct CoordId {
  int index = -1;
};

// What a builder-level expression refers to.
struct VecTermRef {
  bool is_vector = false;  // false: point, true: unit vector
  int index = -1;          // PointId or VectorId index
  Mat3 coeff = Mat3::Identity();
};

// Builder-level expression: linear combination of points/vectors plus a constant.
struct VecExpr {
  std::vector<VecTermRef> terms;
  Vec3 constant = Vec3::Zero();

  static VecExpr point(PointId p);
  static VecExpr vector(VectorId u);
  static VecExpr fixed(const Vec3& v);
  static VecExpr diff(PointId to, PointId from);  // to - from
  static VecExpr diff(const VecExpr& to, const VecExpr& from);
  VecExpr& add(const VecExpr& other, const Mat3& coeff = Mat3::Identity());
  VecExpr& scale(double s);
};

// Element-level (compiled) expression over an element's local columns. col is the local
// column of the first of the D components, coord the index in q of that component.
// Most terms are +-x (point differences, unit vectors): `scalar` marks coeff = s I, which
// value(), rate() and add_gradient() then apply as one scaling instead of a 3x3 product.
struct LocalTerm {
  int col = 0;
  int coord = 0;
  Mat3 coeff = Mat3::Identity();
  bool scalar = true;
  double s = 1.0;
};

struct LocalExpr {
  std::vector<LocalTerm> terms;
  Vec3 constant = Vec3::Zero();
  int dim = 3;

  void add_term(int col, int coord, const Mat3& coeff) {
    LocalTerm t{col, coord, coeff, false, coeff(0, 0)};
    // Only the first dim columns act: planar coordinates read with z = 0.
    const Mat3 si = t.s * Mat3::Identity();
    t.scalar = coeff.leftCols(dim) == si.leftCols(dim);
    terms.push_back(t);
  }

  Vec3 value(const double* q) const {
    Vec3 v = constant;
    for (const auto& t : terms) add(t, q + t.coord, v);
    return v;
  }
  // Time derivative (the constant drops out).
  Vec3 rate(const double* qd) const {
    Vec3 v = Vec3::Zero();
    for (const auto& t : terms) add(t, qd + t.coord, v);
    return v;
  }
  // jrow[col + j] += (w^T C)_j: the derivative of w . expr, for a constant w.
  void add_gradient(const Vec3& w, double* jrow) const {
    for (const auto& t : terms) {
      double* g = jrow + t.col;
      if (t.scalar) {
        for (int j = 0; j < dim; ++j) g[j] += t.s * w[j];
      } else {
        const Vec3 c = t.coeff.transpose() * w;
        for (int j = 0; j < dim; ++j) g[j] += c[j];
      }
    }
  }
  bool empty() const { return terms.empty(); }

 private:
  void add(const LocalTerm& t, const double* p, Vec3& v) const {
    const double z = dim == 3 ? p[2] : 0.0;
    if (t.scalar) {
      v[0] += t.s * p[0];
      v[1] += t.s * p[1];
      v[2] += t.s * z;
    } else {
      v.noalias() += t.coeff * Vec3(p[0], p[1], z);
    }
  }
};

// The planar 90-degree rotation, embedded in 3x3 (z untouched).
inline Mat3 rot90() {
  Mat3 r = Mat3::Zero();
  r(0, 1) = -1.0;
  r(1, 0) = 1.0;
  return r;
}

}  // namespace twin::mbs
