#pragma once
// The primitive constraint equations every joint is made of. All are polynomial in the
// natural coordinates except the angle equations (cos/sin of a relative angle), so their
// Jacobians and (d/dt Phi_q) qd terms are exact and cheap.
#include <optional>

#include "twin/mbs/element.hpp"
#include "twin/mbs/time_function.hpp"
#include "twin/mbs/vec_expr.hpp"

namespace twin::mbs {

// a = 0 (dim rows): coincident points, points fixed to a body frame.
class LinearConstraint final : public Constraint {
 public:
  explicit LinearConstraint(LocalExpr a) : a_(std::move(a)) {}
  int rows() const override { return a_.dim; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;

 private:
  LocalExpr a_;
};

// a . b = value (1 row): constant distances, unit length, constant angles, perpendicularity.
class DotConstraint final : public Constraint {
 public:
  DotConstraint(LocalExpr a, LocalExpr b, double value, bool same);
  int rows() const override { return 1; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;

 private:
  LocalExpr a_, b_;
  double value_;
  bool same_;  // a and b are the same expression (|a|^2 = value)
  // |s0 x0 + s1 x1 + c|^2 = value, the length of a bar (most rows of most models): done
  // without the expression machinery (a third of the cost of a step was there).
  bool bar_ = false;
  int col0_ = 0, col1_ = 0, coord0_ = 0, coord1_ = 0;
  double s0_ = 0.0, s1_ = 0.0;
};

// a x b = 0: planar 1 row (z component), spatial 3 rows (rank 2; harmless redundancy).
class CrossConstraint final : public Constraint {
 public:
  CrossConstraint(LocalExpr a, LocalExpr b) : a_(std::move(a)), b_(std::move(b)) {}
  int rows() const override { return a_.dim == 2 ? 1 : 3; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;

 private:
  LocalExpr a_, b_;
};

// Relative angle theta from a to b, one equation:
//   (a x b) . n cos(theta) - (a . b) sin(theta) = |a| |b| sin(angle(a, b) - theta) = 0,
// n = +z in planar models, else the axis expression (unit length). Its derivative in
// theta is -|a||b| at the solution, for every angle; it has no component along the
// lengths of a and b, which the bodies' own equations fix (a cos/sin pair of equations
// would fix them twice, and the two penalty forces then fight: a spurious torque in the
// penalty formulation). Its other root, theta + pi, is avoided by starting near the angle.
class AngleConstraint final : public Constraint {
 public:
  AngleConstraint(LocalExpr a, LocalExpr b, std::optional<LocalExpr> n, int theta_col, int theta_coord)
      : a_(std::move(a)), b_(std::move(b)), n_(std::move(n)), theta_col_(theta_col), theta_coord_(theta_coord) {
    fixed_from_ = !n_ && a_.dim == 2 && a_.empty() && b_.dim == 2;
    for (const auto& t : b_.terms) fixed_from_ = fixed_from_ && t.scalar;
  }
  int rows() const override { return 1; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;

 private:
  LocalExpr a_, b_;
  std::optional<LocalExpr> n_;
  int theta_col_, theta_coord_;
  // Planar, from a fixed direction (the x axis, say) to a point difference: the common
  // crank angle, in scalar arithmetic (the general path builds 3-vectors and cross
  // products, 3 times the instructions).
  bool fixed_from_ = false;
};

// Distance coordinate s along an axis: d . n / ln - s = 0 (n of constant length ln), or
// Euclidean: d . d - s^2 = 0. d = b - a.
class DistanceConstraint final : public Constraint {
 public:
  DistanceConstraint(LocalExpr d, std::optional<LocalExpr> n, double ln, int s_col, int s_coord)
      : d_(std::move(d)), n_(std::move(n)), ln_(ln), s_col_(s_col), s_coord_(s_coord) {}
  int rows() const override { return 1; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;

 private:
  LocalExpr d_;
  std::optional<LocalExpr> n_;
  double ln_;
  int s_col_, s_coord_;
};

// A massless link from a location to a point that slides along a unit vector u from a
// location b by the coordinate r: |e - r u|^2 - L^2 = 0, e = a - b (a steering rack's
// tie rod, the rack travel r driven: three coordinates and three equations fewer than a
// rack-end point held on the rack's axis).
class SlidingLinkConstraint final : public Constraint {
 public:
  SlidingLinkConstraint(LocalExpr e, LocalExpr u, int r_col, int r_coord, double length)
      : e_(std::move(e)), u_(std::move(u)), r_col_(r_col), r_coord_(r_coord), l2_(length * length) {}
  int rows() const override { return 1; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;

 private:
  LocalExpr e_, u_;
  int r_col_, r_coord_;
  double l2_;
};

// q_c - f(t) = 0: kinematic guidance of a coordinate by time or by an input.
class DriverConstraint final : public Constraint {
 public:
  DriverConstraint(int coord, TimeFunction f) : coord_(coord), f_(std::move(f)) {}
  int rows() const override { return 1; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override;
  void jdot_qd(const EvalContext& x, double* out) const override;
  bool time_dependent() const override { return true; }
  void time_derivatives(const EvalContext& x, double* phi_t, double* phi_tt) const override;

 private:
  int coord_;
  TimeFunction f_;
};

}  // namespace twin::mbs
