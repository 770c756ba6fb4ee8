#include "twin/mbs/model_builder.hpp"

#include "twin/mbs/rotor.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "twin/mbs/constraints.hpp"

namespace twin::mbs {

namespace {
std::string at(const std::string& where) { return where.empty() ? std::string() : where + ": "; }

bool finite(const Vec3& v) { return v.allFinite(); }
}  // namespace

int ColumnMap::column(int coord) {
  for (size_t i = 0; i < dofs_.size(); ++i)
    if (dofs_[i] == coord) return static_cast<int>(i);
  dofs_.push_back(coord);
  return static_cast<int>(dofs_.size()) - 1;
}

ModelBuilder::ModelBuilder(std::string name, int dim) : name_(std::move(name)), dim_(dim) {
  if (dim != 2 && dim != 3) throw ModelError("model '" + name_ + "': dimension must be 2 or 3");
}

void ModelBuilder::check_name(const std::string& name, const std::string& where) const {
  if (name.empty()) throw ModelError(at(where) + "empty name");
  if (find_point(name) || find_vector(name) || find_coord(name) || find_body(name))
    throw ModelError(at(where) + "name '" + name + "' is already used");
}

int ModelBuilder::add_coordinate(const std::string& name, CoordinateKind kind, double initial) {
  coords_.push_back({name, kind});
  q0_.push_back(initial);
  qd0_.push_back(0.0);
  coord_where_.push_back(context_);
  return static_cast<int>(coords_.size()) - 1;
}

PointId ModelBuilder::add_point(const std::string& name, const Vec3& position, bool fixed,
                                const std::string& where) {
  check_name(name, where);
  if (!finite(position)) throw ModelError(at(where) + "point '" + name + "': position is not finite");
  PointInfo p{name, fixed, -1, position};
  if (dim_ == 2) p.position.z() = 0.0;
  if (!fixed) {
    static const char* axes[] = {".x", ".y", ".z"};
    for (int k = 0; k < dim_; ++k) {
      const int c = add_coordinate(name + axes[k], CoordinateKind::point, p.position[k]);
      coord_where_[c] = where;
      if (k == 0) p.coord = c;
    }
  }
  points_.push_back(p);
  return PointId{static_cast<int>(points_.size()) - 1};
}

VectorId ModelBuilder::add_vector(const std::string& name, const Vec3& direction, bool fixed,
                                  const std::string& where) {
  check_name(name, where);
  if (dim_ != 3) throw ModelError(at(where) + "unit vector '" + name + "': only spatial models have unit vectors");
  if (!finite(direction) || direction.norm() < 1e-12)
    throw ModelError(at(where) + "unit vector '" + name + "': direction must be finite and non-zero");
  VectorInfo v{name, fixed, -1, direction.normalized()};
  if (!fixed) {
    static const char* axes[] = {".x", ".y", ".z"};
    for (int k = 0; k < 3; ++k) {
      const int c = add_coordinate(name + axes[k], CoordinateKind::vector, v.direction[k]);
      coord_where_[c] = where;
      if (k == 0) v.coord = c;
    }
  }
  vectors_.push_back(v);
  return VectorId{static_cast<int>(vectors_.size()) - 1};
}

std::optional<PointId> ModelBuilder::find_point(const std::string& name) const {
  for (size_t i = 0; i < points_.size(); ++i)
    if (points_[i].name == name) return PointId{static_cast<int>(i)};
  return std::nullopt;
}

std::optional<VectorId> ModelBuilder::find_vector(const std::string& name) const {
  for (size_t i = 0; i < vectors_.size(); ++i)
    if (vectors_[i].name == name) return VectorId{static_cast<int>(i)};
  return std::nullopt;
}

std::optional<CoordId> ModelBuilder::find_coord(const std::string& name) const {
  for (size_t i = 0; i < coords_.size(); ++i)
    if (coords_[i].name == name) return CoordId{static_cast<int>(i)};
  return std::nullopt;
}

std::optional<int> ModelBuilder::find_body(const std::string& name) const {
  for (size_t i = 0; i < bodies_.size(); ++i)
    if (bodies_[i].name == name) return static_cast<int>(i);
  return std::nullopt;
}

std::optional<int> ModelBuilder::find_input(const std::string& name) const {
  for (size_t i = 0; i < inputs_.size(); ++i)
    if (inputs_[i].name == name) return static_cast<int>(i);
  return std::nullopt;
}

CoordId ModelBuilder::point_coord(PointId p, int axis, const std::string& where) const {
  const PointInfo& info = points_.at(p.index);
  if (info.fixed) throw ModelError(at(where) + "point '" + info.name + "' is fixed: it has no coordinates");
  if (axis < 0 || axis >= dim_) throw ModelError(at(where) + "point '" + info.name + "': no such axis");
  return CoordId{info.coord + axis};
}

CoordId ModelBuilder::vector_coord(VectorId u, int axis, const std::string& where) const {
  const VectorInfo& info = vectors_.at(u.index);
  if (info.fixed) throw ModelError(at(where) + "vector '" + info.name + "' is fixed: it has no coordinates");
  if (axis < 0 || axis >= 3) throw ModelError(at(where) + "vector '" + info.name + "': no such axis");
  return CoordId{info.coord + axis};
}

Vec3 ModelBuilder::value_at_initial(const VecExpr& e) const {
  Vec3 v = e.constant;
  for (const auto& t : e.terms) {
    const Vec3 x = t.is_vector ? vectors_.at(t.index).direction : points_.at(t.index).position;
    v += t.coeff * x;
  }
  if (dim_ == 2) v.z() = 0.0;
  return v;
}

LocalExpr ModelBuilder::compile(const VecExpr& e, ColumnMap& cols) const {
  LocalExpr out;
  out.dim = dim_;
  out.constant = e.constant;
  // Terms of one point or vector summed, and those whose coefficients cancel or are zero
  // dropped before they take a column: the difference of two locations on one body loses
  // its origin, a location with a zero local coordinate that axis. (On the car, a quarter
  // of the pairs of Jacobian entries the assembly sums were of such columns: exact zeros.)
  std::vector<VecTermRef> terms;
  for (const auto& t : e.terms) {
    auto same = std::find_if(terms.begin(), terms.end(),
                             [&](const VecTermRef& u) { return u.is_vector == t.is_vector && u.index == t.index; });
    if (same == terms.end())
      terms.push_back(t);
    else
      same->coeff += t.coeff;
  }
  for (const auto& t : terms) {
    if ((t.coeff.array() == 0.0).all()) continue;
    const bool fixed = t.is_vector ? vectors_.at(t.index).fixed : points_.at(t.index).fixed;
    if (fixed) {
      out.constant += t.coeff * (t.is_vector ? vectors_[t.index].direction : points_[t.index].position);
      continue;
    }
    const int coord = t.is_vector ? vectors_[t.index].coord : points_[t.index].coord;
    const int col = cols.column(coord);
    for (int k = 1; k < dim_; ++k) cols.column(coord + k);
    out.add_term(col, coord, t.coeff);
  }
  if (dim_ == 2) out.constant.z() = 0.0;
  return out;
}

int ModelBuilder::compile_coord(CoordId c, ColumnMap& cols) const { return cols.column(c.index); }

void ModelBuilder::add_constraint(std::unique_ptr<Constraint> c, const std::string& label) {
  if (c->cols() == 0)
    throw ModelError(at(context_) + "'" + label +
                     "': the equation involves no coordinates (every term is fixed, or the terms cancel: two "
                     "locations on one body)");
  c->set_label(label);
  constraints_.push_back(std::move(c));
  constraint_where_.push_back(context_);
}

// ---- relative coordinates -----------------------------------------------------------
CoordId ModelBuilder::add_angle(const std::string& name, const VecExpr& from, const VecExpr& to,
                                double initial, const std::optional<VecExpr>& axis,
                                const std::string& where) {
  check_name(name, where);
  const Vec3 a = value_at_initial(from), b = value_at_initial(to);
  const double la = a.norm(), lb = b.norm();
  if (la < 1e-12 || lb < 1e-12)
    throw ModelError(at(where) + "angle '" + name + "': a direction has zero length at the initial position");
  if (dim_ == 3 && !axis) throw ModelError(at(where) + "angle '" + name + "': a spatial angle needs an axis");
  Vec3 n(0, 0, 1);
  if (axis) {
    n = value_at_initial(*axis);
    if (std::abs(n.norm() - 1.0) > 1e-9)
      throw ModelError(at(where) + "angle '" + name + "': the axis must have unit length");
  }
  const double measured = std::atan2(n.dot(a.cross(b)), a.dot(b));
  // A given initial value keeps the branch the user meant (angles may exceed pi).
  if (std::isnan(initial)) initial = measured;
  const int c = add_coordinate(name, CoordinateKind::angle, initial);
  coord_where_[c] = where;
  ColumnMap cols;
  LocalExpr la_e = compile(from, cols), lb_e = compile(to, cols);
  std::optional<LocalExpr> ln;
  if (axis) ln = compile(*axis, cols);
  const int col = cols.column(c);
  auto k = std::make_unique<AngleConstraint>(la_e, lb_e, ln, col, c);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), "angle '" + name + "'");
  return CoordId{c};
}

CoordId ModelBuilder::add_distance(const std::string& name, PointId a, PointId b, double initial,
                                   const std::optional<VecExpr>& axis, const std::string& where) {
  return add_distance(name, VecExpr::point(a), VecExpr::point(b), initial, axis, where);
}

CoordId ModelBuilder::add_distance(const std::string& name, const VecExpr& a, const VecExpr& b, double initial,
                                   const std::optional<VecExpr>& axis, const std::string& where) {
  check_name(name, where);
  const VecExpr d = VecExpr::diff(b, a);
  const Vec3 d0 = value_at_initial(d);
  double ln = 1.0;
  double measured = d0.norm();
  if (axis) {
    const Vec3 n = value_at_initial(*axis);
    ln = n.norm();
    if (ln < 1e-12) throw ModelError(at(where) + "distance '" + name + "': the axis has zero length");
    measured = d0.dot(n) / ln;
  }
  if (std::isnan(initial)) initial = measured;
  const int c = add_coordinate(name, CoordinateKind::distance, initial);
  coord_where_[c] = where;
  ColumnMap cols;
  LocalExpr de = compile(d, cols);
  std::optional<LocalExpr> ne;
  if (axis) ne = compile(*axis, cols);
  const int col = cols.column(c);
  auto k = std::make_unique<DistanceConstraint>(de, ne, ln, col, c);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), "distance '" + name + "'");
  return CoordId{c};
}

// ---- bodies -------------------------------------------------------------------------
// M = m A0^T A0 + sum_k mc_k (A0^T A_k + A_k^T A0) + sum_kl J_kl A_k^T A_l for
// r(c) = A0 x + sum_k c_k A_k x (+ constants): the exact mass matrix of a rigid body whose
// material points are linear in its natural coordinates x.
void ModelBuilder::add_gravity_terms(const std::vector<int>& dofs, const Eigen::MatrixXd& Ct_mass) {
  // Ct_mass: (dim x n) = integral C dm over the body; Q_g = Ct_mass^T g at build().
  first_moments_.push_back({dofs, Ct_mass});
}

void ModelBuilder::add_mass_block(const std::string& body, const std::vector<int>& dofs,
                                  const Eigen::MatrixXd& M) {
  mass_.push_back({body, dofs, M});
}

namespace {
// Dense (dim x cols) matrix of a compiled expression's linear part.
Eigen::MatrixXd expr_matrix(const LocalExpr& e, int cols, int dim) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(dim, cols);
  for (const auto& t : e.terms) A.block(0, t.col, dim, dim) += t.coeff.topLeftCorner(dim, dim);
  return A;
}

LocalExpr globalize(LocalExpr e) {
  for (auto& t : e.terms) t.col = t.coord;
  return e;
}
}  // namespace

int ModelBuilder::add_bar(const std::string& name, PointId i, PointId j, double mass,
                          const std::string& where, double length) {
  check_name(name, where);
  if (!(mass >= 0.0) || !std::isfinite(mass))
    throw ModelError(at(where) + "bar '" + name + "': mass must be finite and >= 0");
  const VecExpr d = VecExpr::diff(j, i);
  if (!std::isnan(length) && !(length > 0.0 && std::isfinite(length)))
    throw ModelError(at(where) + "bar '" + name + "': length must be finite and > 0");
  const double L = std::isnan(length) ? value_at_initial(d).norm() : length;
  if (L < 1e-12) throw ModelError(at(where) + "bar '" + name + "': its two points coincide");
  if (points_[i.index].fixed && points_[j.index].fixed)
    throw ModelError(at(where) + "bar '" + name + "': both points are fixed");
  ColumnMap cols;
  LocalExpr e = compile(d, cols);
  auto k = std::make_unique<DotConstraint>(e, e, L * L, true);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), "bar '" + name + "' length");

  // Frame: origin i, basis (j - i) [, R90 (j - i) in planar models].
  BodyExprs ex{VecExpr::point(i), {d}};
  BodyInfo info;
  info.name = name;
  info.mass = mass;
  info.origin_ref = points_[i.index].position;
  info.basis_ref = Mat3::Identity();
  info.basis_ref.col(0) = value_at_initial(d);
  if (dim_ == 2) {
    ex.basis.push_back(VecExpr().add(d, rot90()));
    info.basis_ref.col(1) = rot90() * info.basis_ref.col(0);
  } else {
    // A spatial bar has no transverse frame; keep an orthogonal completion for reference.
    const Vec3 e1 = info.basis_ref.col(0) / L;
    Vec3 t = std::abs(e1.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    info.basis_ref.col(1) = e1.cross(t).normalized() * L;
    info.basis_ref.col(2) = e1.cross(info.basis_ref.col(1));
  }
  info.cog_local = Vec3(0.5, 0.0, 0.0);
  ColumnMap bc;
  LocalExpr o = compile(ex.origin, bc);
  LocalExpr b1 = compile(ex.basis[0], bc);
  info.origin = globalize(o);
  info.basis.push_back(globalize(b1));
  if (dim_ == 2) info.basis.push_back(globalize(compile(ex.basis[1], bc)));
  if (mass > 0.0) {
    const int n = static_cast<int>(bc.dofs().size());
    const Eigen::MatrixXd A0 = expr_matrix(o, n, dim_), A1 = expr_matrix(b1, n, dim_);
    // Uniform slender bar: mc = m/2, J11 = m/3 (c in [0, 1]).
    Eigen::MatrixXd M = mass * A0.transpose() * A0 +
                        mass / 2.0 * (A0.transpose() * A1 + A1.transpose() * A0) +
                        mass / 3.0 * A1.transpose() * A1;
    add_mass_block(name, bc.dofs(), M);
    add_gravity_terms(bc.dofs(), mass * A0 + mass / 2.0 * A1);
  }
  bodies_.push_back(info);
  body_exprs_.push_back(ex);
  return static_cast<int>(bodies_.size()) - 1;
}

int ModelBuilder::add_planar_body(const std::string& name, const std::vector<PointId>& pts,
                                  double mass, const Vec3& cog, double inertia_cog,
                                  const std::string& where) {
  check_name(name, where);
  if (dim_ != 2) throw ModelError(at(where) + "body '" + name + "': a planar body in a spatial model");
  if (pts.size() < 2) throw ModelError(at(where) + "body '" + name + "': needs at least two points");
  if (!(mass >= 0.0) || !std::isfinite(mass) || !(inertia_cog >= 0.0) || !std::isfinite(inertia_cog))
    throw ModelError(at(where) + "body '" + name + "': mass and inertia must be finite and >= 0");
  if (!finite(cog)) throw ModelError(at(where) + "body '" + name + "': cog is not finite");
  const VecExpr d = VecExpr::diff(pts[1], pts[0]);
  const Vec3 e1 = value_at_initial(d);
  const double L = e1.norm();
  if (L < 1e-12) throw ModelError(at(where) + "body '" + name + "': its first two points coincide");
  bool all_fixed = true;
  for (auto p : pts) all_fixed = all_fixed && points_[p.index].fixed;
  if (all_fixed) throw ModelError(at(where) + "body '" + name + "': all its points are fixed");

  ColumnMap cols;
  LocalExpr de = compile(d, cols);
  auto k = std::make_unique<DotConstraint>(de, de, L * L, true);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), "body '" + name + "' rigid (distance " + points_[pts[0].index].name +
                                   "-" + points_[pts[1].index].name + ")");

  BodyExprs ex{VecExpr::point(pts[0]), {d, VecExpr().add(d, rot90())}};
  BodyInfo info;
  info.name = name;
  info.mass = mass;
  info.origin_ref = points_[pts[0].index].position;
  info.basis_ref = Mat3::Identity();
  info.basis_ref.col(0) = e1;
  info.basis_ref.col(1) = rot90() * e1;
  const Eigen::Matrix2d X = info.basis_ref.topLeftCorner<2, 2>();
  const Eigen::Matrix2d Xi = X.inverse();
  // Further points are fixed to the frame: p_k - p_0 - c1 e1 - c2 R90 e1 = 0 (linear).
  for (size_t m = 2; m < pts.size(); ++m) {
    const Eigen::Vector2d c = Xi * (points_[pts[m].index].position - info.origin_ref).head<2>();
    VecExpr lin = VecExpr::diff(pts[m], pts[0]);
    lin.add(d, -c[0] * Mat3::Identity()).add(d, -c[1] * rot90());
    ColumnMap lc;
    auto l = std::make_unique<LinearConstraint>(compile(lin, lc));
    l->set_dofs(lc.dofs());
    add_constraint(std::move(l), "body '" + name + "' rigid (point " + points_[pts[m].index].name + ")");
  }
  const Eigen::Vector2d g = (cog - info.origin_ref).head<2>();
  const Eigen::Vector2d cbar = Xi * g;
  info.cog_local = Vec3(cbar[0], cbar[1], 0.0);
  ColumnMap bc;
  LocalExpr o = compile(ex.origin, bc), b1 = compile(ex.basis[0], bc), b2 = compile(ex.basis[1], bc);
  info.origin = globalize(o);
  info.basis = {globalize(b1), globalize(b2)};
  if (mass > 0.0 || inertia_cog > 0.0) {
    // Only the trace of the planar second-moment tensor matters: J_cog = I/2 * E.
    const Eigen::Matrix2d Jo = 0.5 * inertia_cog * Eigen::Matrix2d::Identity() + mass * g * g.transpose();
    const Eigen::Matrix2d J = Xi * Jo * Xi.transpose();
    const int n = static_cast<int>(bc.dofs().size());
    const Eigen::MatrixXd A0 = expr_matrix(o, n, 2);
    const Eigen::MatrixXd A[2] = {expr_matrix(b1, n, 2), expr_matrix(b2, n, 2)};
    Eigen::MatrixXd M = mass * A0.transpose() * A0;
    Eigen::MatrixXd C = mass * A0;
    for (int a = 0; a < 2; ++a) {
      M += mass * cbar[a] * (A0.transpose() * A[a] + A[a].transpose() * A0);
      C += mass * cbar[a] * A[a];
      for (int b = 0; b < 2; ++b) M += J(a, b) * A[a].transpose() * A[b];
    }
    add_mass_block(name, bc.dofs(), M);
    add_gravity_terms(bc.dofs(), C);
  }
  bodies_.push_back(info);
  body_exprs_.push_back(ex);
  return static_cast<int>(bodies_.size()) - 1;
}

std::string ModelBuilder::expr_key(const VecExpr& e) {
  std::vector<std::string> parts;
  for (const auto& t : e.terms) {
    std::ostringstream os;
    os.precision(17);
    os << (t.is_vector ? 'u' : 'p') << t.index << ':' << t.coeff(0, 0) << ',' << t.coeff(1, 1) << ',' << t.coeff(2, 2)
       << ',' << t.coeff(0, 1) << ',' << t.coeff(1, 0);
    parts.push_back(os.str());
  }
  std::sort(parts.begin(), parts.end());
  std::string k;
  for (const auto& p : parts) k += p + ";";
  return k;
}

int ModelBuilder::add_spatial_body(const std::string& name, const std::vector<PointId>& pts,
                                   const std::vector<VectorId>& vecs, double mass, const Vec3& cog,
                                   const Mat3& inertia_cog, const std::string& where) {
  check_name(name, where);
  if (dim_ != 3) throw ModelError(at(where) + "body '" + name + "': a spatial body in a planar model");
  if (pts.empty()) throw ModelError(at(where) + "body '" + name + "': needs at least one point");
  if (!(mass >= 0.0) || !std::isfinite(mass) || !inertia_cog.allFinite() || !finite(cog))
    throw ModelError(at(where) + "body '" + name + "': mass, cog and inertia must be finite, mass >= 0");
  // Candidate directions in order: p_k - p_0, then unit vectors; take three independent ones.
  struct Dir {
    VecExpr e;
    std::string what;
  };
  std::vector<Dir> cand;
  for (size_t k = 1; k < pts.size(); ++k)
    cand.push_back({VecExpr::diff(pts[k], pts[0]), "point " + points_[pts[k].index].name});
  for (auto u : vecs) cand.push_back({VecExpr::vector(u), "vector " + vectors_[u.index].name});
  std::vector<int> basis_idx;
  Mat3 X = Mat3::Zero();
  for (size_t k = 0; k < cand.size() && basis_idx.size() < 3; ++k) {
    const Vec3 v = value_at_initial(cand[k].e);
    Mat3 trial = X;
    trial.col(static_cast<Eigen::Index>(basis_idx.size())) = v;
    // Independent of those taken so far: rank grows.
    Eigen::FullPivLU<Eigen::MatrixXd> lu(trial.leftCols(static_cast<Eigen::Index>(basis_idx.size() + 1)));
    lu.setThreshold(1e-9);
    if (lu.rank() == static_cast<Eigen::Index>(basis_idx.size() + 1)) {
      X = trial;
      basis_idx.push_back(static_cast<int>(k));
    }
  }
  if (basis_idx.size() < 3)
    throw ModelError(at(where) + "body '" + name +
                     "': its points and unit vectors span fewer than three directions (use a bar for a slender body)");
  std::vector<bool> in_basis(cand.size(), false);
  for (int k : basis_idx) in_basis[k] = true;
  const Mat3 Xi = X.inverse();
  const Vec3 o_ref = points_[pts[0].index].position;

  // Rigid-body conditions on the basis: all dot products constant (6 equations), less
  // those another body already holds (bodies sharing a unit vector, a wheel and its
  // knuckle on their axle, would both hold it at unit length: a redundant row).
  for (size_t a = 0; a < 3; ++a)
    for (size_t b = a; b < 3; ++b) {
      const VecExpr& ea = cand[basis_idx[a]].e;
      const VecExpr& eb = cand[basis_idx[b]].e;
      std::string ka = expr_key(ea), kb = expr_key(eb);
      if (kb < ka) std::swap(ka, kb);
      if (!rigid_dots_.insert(ka + "|" + kb).second) continue;
      ColumnMap cols;
      LocalExpr la = compile(ea, cols), lb = compile(eb, cols);
      const double value = X.col(static_cast<Eigen::Index>(a)).dot(X.col(static_cast<Eigen::Index>(b)));
      auto k = std::make_unique<DotConstraint>(la, lb, value, a == b);
      k->set_dofs(cols.dofs());
      add_constraint(std::move(k), "body '" + name + "' rigid (" + cand[basis_idx[a]].what + " . " +
                                       cand[basis_idx[b]].what + ")");
    }
  // Everything else fixed to the frame: e - sum c_k basis_k = 0.
  for (size_t k = 0; k < cand.size(); ++k) {
    if (in_basis[k]) continue;
    const Vec3 c = Xi * value_at_initial(cand[k].e);
    VecExpr lin = cand[k].e;
    for (int a = 0; a < 3; ++a) lin.add(cand[basis_idx[a]].e, -c[a] * Mat3::Identity());
    ColumnMap lc;
    auto l = std::make_unique<LinearConstraint>(compile(lin, lc));
    l->set_dofs(lc.dofs());
    add_constraint(std::move(l), "body '" + name + "' rigid (" + cand[k].what + ")");
  }
  BodyExprs ex{VecExpr::point(pts[0]), {}};
  for (int k : basis_idx) ex.basis.push_back(cand[k].e);
  BodyInfo info;
  info.name = name;
  info.mass = mass;
  info.origin_ref = o_ref;
  info.basis_ref = X;
  info.cog_local = Xi * (cog - o_ref);
  ColumnMap bc;
  LocalExpr o = compile(ex.origin, bc);
  info.origin = globalize(o);
  for (const auto& e : ex.basis) info.basis.push_back(globalize(compile(e, bc)));
  bodies_.push_back(info);
  body_exprs_.push_back(ex);
  const int body = static_cast<int>(bodies_.size()) - 1;
  add_spatial_mass(body, name, mass, cog, inertia_cog);
  return body;
}

void ModelBuilder::add_spatial_mass(int body, const std::string& label, double mass, const Vec3& cog,
                                    const Mat3& inertia_cog) {
  if (!(mass > 0.0)) return;
  const BodyInfo& info = bodies_.at(static_cast<size_t>(body));
  const BodyExprs& ex = body_exprs_.at(static_cast<size_t>(body));
  const Mat3 Xi = info.basis_ref.inverse();
  const Vec3 g = cog - info.origin_ref;
  const Vec3 cbar = Xi * g;
  ColumnMap bc;
  LocalExpr o = compile(ex.origin, bc);
  std::vector<LocalExpr> bl;
  for (const auto& e : ex.basis) bl.push_back(compile(e, bc));
  // Second moments about the cog from the inertia tensor: J = tr(I)/2 E - I.
  const Mat3 Jcog = 0.5 * inertia_cog.trace() * Mat3::Identity() - inertia_cog;
  const Mat3 J = Xi * (Jcog + mass * g * g.transpose()) * Xi.transpose();
  const int n = static_cast<int>(bc.dofs().size());
  const Eigen::MatrixXd A0 = expr_matrix(o, n, 3);
  std::vector<Eigen::MatrixXd> A;
  for (const auto& e : bl) A.push_back(expr_matrix(e, n, 3));
  Eigen::MatrixXd M = mass * A0.transpose() * A0;
  Eigen::MatrixXd C = mass * A0;
  for (int a = 0; a < 3; ++a) {
    M += mass * cbar[a] * (A0.transpose() * A[a] + A[a].transpose() * A0);
    C += mass * cbar[a] * A[a];
    for (int b = 0; b < 3; ++b) M += J(a, b) * A[a].transpose() * A[b];
  }
  add_mass_block(label, bc.dofs(), M);
  add_gravity_terms(bc.dofs(), C);
}

CoordId ModelBuilder::add_rotor(const std::string& name, int carrier, VectorId axis, VectorId reference,
                                double mass, const Vec3& cog, const Mat3& inertia_cog,
                                const std::string& spin, double initial_angle, const std::string& where) {
  check_name(name, where);
  const std::string what = at(where) + "rotor '" + name + "': ";
  if (dim_ != 3) throw ModelError(what + "a rotor needs a spatial model (dimension: 3)");
  if (carrier < 0 || static_cast<size_t>(carrier) >= bodies_.size() ||
      body_exprs_[static_cast<size_t>(carrier)].basis.size() != 3)
    throw ModelError(what + "its carrier must be a spatial body");
  const VectorInfo& va = vectors_.at(axis.index);
  const VectorInfo& vr = vectors_.at(reference.index);
  if (va.fixed || vr.fixed) throw ModelError(what + "the axis and the reference must be moving unit vectors of the carrier");
  const Vec3 a = va.direction;
  if (std::abs(a.dot(vr.direction)) > 1e-9)
    throw ModelError(what + "the carrier's reference vector '" + vr.name + "' must be perpendicular to the axis '" + va.name + "'");
  if (!(mass >= 0.0) || !std::isfinite(mass) || !inertia_cog.allFinite() || !finite(cog))
    throw ModelError(what + "mass, cog and inertia must be finite, mass >= 0");
  // Balanced and axially symmetric: I a = Is a and I = It on the plane normal to a, or the
  // rotor's inertia would turn with its spin.
  const double is = a.dot(inertia_cog * a);
  const Mat3 P = Mat3::Identity() - a * a.transpose();
  const double it = 0.5 * (P * inertia_cog * P).trace();
  const Mat3 sym = it * P + is * a * a.transpose();
  if ((inertia_cog - sym).norm() > 1e-9 * std::max(1e-12, inertia_cog.norm()))
    throw ModelError(what + "its inertia must be symmetric about its axis (axial " + std::to_string(is) +
                     ", transverse " + std::to_string(it) + " kg m^2 expected on the principal axes)");
  if (!(is > 0.0)) throw ModelError(what + "its axial inertia must be > 0");
  if (!std::isfinite(initial_angle)) throw ModelError(what + "the initial angle of '" + spin + "' must be finite");
  // The rotor's rigid part (mass, transverse inertia, axial inertia times the carrier's
  // own rate about the axis) moves with the carrier.
  add_spatial_mass(carrier, "rotor " + name, mass, cog, sym);
  check_name(spin, where);
  const int c = add_coordinate(spin, CoordinateKind::angle, initial_angle);
  coord_where_.back() = where;
  add_mass_block("rotor " + name, {c}, Eigen::MatrixXd::Constant(1, 1, is));
  auto f = make_rotor_coupling(is);
  std::vector<int> dofs;
  for (int k = 0; k < 3; ++k) dofs.push_back(vector_coord(axis, k, where).index);
  for (int k = 0; k < 3; ++k) dofs.push_back(vector_coord(reference, k, where).index);
  dofs.push_back(c);
  f->set_dofs(std::move(dofs));
  f->set_label("rotor '" + name + "' (gyroscopic coupling)");
  add_force(std::move(f));
  return CoordId{c};
}

void ModelBuilder::add_point_mass(PointId p, double mass, const std::string& where) {
  const PointInfo& info = points_.at(p.index);
  if (info.fixed) throw ModelError(at(where) + "point mass on fixed point '" + info.name + "'");
  if (!(mass > 0.0) || !std::isfinite(mass))
    throw ModelError(at(where) + "point mass on '" + info.name + "': mass must be finite and > 0");
  std::vector<int> dofs;
  for (int k = 0; k < dim_; ++k) dofs.push_back(info.coord + k);
  add_mass_block("point mass " + info.name, dofs, mass * Eigen::MatrixXd::Identity(dim_, dim_));
  add_gravity_terms(dofs, mass * Eigen::MatrixXd::Identity(dim_, dim_));
}

VecExpr ModelBuilder::body_point(int body, const Vec3& world_ref) const {
  const BodyInfo& b = bodies_.at(static_cast<size_t>(body));
  const BodyExprs& ex = body_exprs_.at(static_cast<size_t>(body));
  const Vec3 r = world_ref - b.origin_ref;
  VecExpr e = ex.origin;
  if (ex.basis.size() == 1) {  // spatial bar: points on its axis only
    const Vec3 e1 = b.basis_ref.col(0);
    const double c = r.dot(e1) / e1.squaredNorm();
    if ((r - c * e1).norm() > 1e-9 * std::max(1.0, e1.norm()))
      throw ModelError("bar '" + b.name + "': a point off its axis cannot be fixed to a spatial bar");
    return e.add(ex.basis[0], c * Mat3::Identity());
  }
  const int n = static_cast<int>(ex.basis.size());
  Vec3 c = Vec3::Zero();
  if (n == 2)
    c.head<2>() = b.basis_ref.topLeftCorner<2, 2>().inverse() * r.head<2>();
  else
    c = b.basis_ref.inverse() * r;
  for (int k = 0; k < n; ++k) e.add(ex.basis[k], c[k] * Mat3::Identity());
  return e;
}

// ---- joints -------------------------------------------------------------------------
void ModelBuilder::add_linear(const std::string& label, const VecExpr& a) {
  ColumnMap cols;
  auto k = std::make_unique<LinearConstraint>(compile(a, cols));
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), label);
}

void ModelBuilder::add_dot(const std::string& label, const VecExpr& a, const VecExpr& b, double value) {
  ColumnMap cols;
  LocalExpr la = compile(a, cols), lb = compile(b, cols);
  auto k = std::make_unique<DotConstraint>(la, lb, value, false);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), label);
}

void ModelBuilder::add_cross(const std::string& label, const VecExpr& a, const VecExpr& b) {
  ColumnMap cols;
  LocalExpr la = compile(a, cols), lb = compile(b, cols);
  auto k = std::make_unique<CrossConstraint>(la, lb);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), label);
}

void ModelBuilder::add_coincident(const std::string& label, PointId a, PointId b) {
  add_linear(label, VecExpr::diff(a, b));
}

void ModelBuilder::add_point_on_line(const std::string& label, PointId p, PointId on,
                                     const VecExpr& direction) {
  add_point_on_line(label, VecExpr::point(p), VecExpr::point(on), direction);
}

void ModelBuilder::add_point_on_plane(const std::string& label, PointId p, PointId on,
                                      const VecExpr& normal) {
  add_point_on_plane(label, VecExpr::point(p), VecExpr::point(on), normal);
}

void ModelBuilder::add_point_on_line(const std::string& label, const VecExpr& p, const VecExpr& on,
                                     const VecExpr& direction) {
  add_cross(label, VecExpr::diff(p, on), direction);
}

void ModelBuilder::add_point_on_plane(const std::string& label, const VecExpr& p, const VecExpr& on,
                                      const VecExpr& normal) {
  add_dot(label, VecExpr::diff(p, on), normal, 0.0);
}

void ModelBuilder::add_link(const std::string& label, const VecExpr& a, const VecExpr& b, double length) {
  if (!(length > 1e-12) || !std::isfinite(length))
    throw ModelError(at(context_) + "link '" + label + "': the length must be positive, got " + std::to_string(length));
  const VecExpr d = VecExpr::diff(b, a);
  ColumnMap cols;
  LocalExpr de = compile(d, cols);
  if (de.terms.empty())
    throw ModelError(at(context_) + "link '" + label + "': both ends are fixed, or on one body (its length cannot change)");
  auto k = std::make_unique<DotConstraint>(de, de, length * length, true);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), label);
}

CoordId ModelBuilder::add_sliding_link(const std::string& label, const VecExpr& a, const VecExpr& b,
                                       const VecExpr& along, const std::string& slide, double initial,
                                       double length, const std::string& where) {
  const std::string what = at(where.empty() ? context_ : where) + "link '" + label + "': ";
  const Vec3 u0 = value_at_initial(along);
  if (std::abs(u0.norm() - 1.0) > 1e-9) throw ModelError(what + "the slide direction must have unit length");
  if (!std::isfinite(initial)) throw ModelError(what + "the initial slide must be finite");
  const Vec3 d0 = value_at_initial(a) - value_at_initial(b) - initial * u0;
  if (std::isnan(length)) length = d0.norm();
  if (!(length > 1e-9) || !std::isfinite(length)) throw ModelError(what + "the length must be positive, got " + std::to_string(length));
  check_name(slide, where);
  const int r = add_coordinate(slide, CoordinateKind::distance, initial);
  coord_where_.back() = where;
  ColumnMap cols;
  LocalExpr e = compile(VecExpr::diff(a, b), cols), u = compile(along, cols);
  const int r_col = cols.column(r);
  auto k = std::make_unique<SlidingLinkConstraint>(e, u, r_col, r, length);
  k->set_dofs(cols.dofs());
  add_constraint(std::move(k), label);
  return CoordId{r};
}

void ModelBuilder::add_parallel(const std::string& label, const VecExpr& a, const VecExpr& b) {
  add_cross(label, a, b);
}

void ModelBuilder::add_perpendicular(const std::string& label, const VecExpr& a, const VecExpr& b) {
  add_dot(label, a, b, 0.0);
}

void ModelBuilder::add_revolute(const std::string& label, PointId a, PointId b, VectorId u, VectorId v) {
  add_coincident(label + " (point)", a, b);
  add_linear(label + " (axis)", VecExpr::diff(VecExpr::vector(u), VecExpr::vector(v)));
}

void ModelBuilder::add_cylindrical(const std::string& label, PointId a, VectorId u, PointId b, VectorId v) {
  add_point_on_line(label + " (point on axis)", b, a, VecExpr::vector(u));
  add_parallel(label + " (parallel axes)", VecExpr::vector(u), VecExpr::vector(v));
}

void ModelBuilder::add_prismatic(const std::string& label, PointId a, const VecExpr& direction,
                                 PointId b, const VecExpr& w1, const VecExpr& w2) {
  if (dim_ != 2) throw ModelError(label + ": use the spatial prismatic joint in a spatial model");
  add_point_on_line(label + " (point on line)", b, a, direction);
  // Constant angle between w1 and w2: whichever of cross and dot is better conditioned.
  const Vec3 a0 = value_at_initial(w1), b0 = value_at_initial(w2);
  const double c = a0.dot(b0), s = a0.x() * b0.y() - a0.y() * b0.x();
  if (std::abs(c) >= std::abs(s))
    add_dot(label + " (no rotation)", w1, VecExpr().add(w2, -rot90()), s);  // cross_z = a . (-R90 b)
  else
    add_dot(label + " (no rotation)", w1, w2, c);
}

void ModelBuilder::add_prismatic_spatial(const std::string& label, PointId a, VectorId u1, VectorId v1,
                                         PointId b, VectorId u2, VectorId v2) {
  add_cylindrical(label, a, u1, b, u2);
  // No rotation about the axis: v1 . v2 = c is stationary under that rotation when v1 and
  // v2 are parallel; then keep (v1 x v2) . u1 instead (whichever is better conditioned).
  const Vec3 w1 = vectors_.at(v1.index).direction, w2 = vectors_.at(v2.index).direction;
  const Vec3 ax = vectors_.at(u1.index).direction;
  const double c = w1.dot(w2), s = w1.cross(w2).dot(ax);
  if (std::abs(s) <= std::abs(c)) {
    // (v1 x v2) . u1 = s  <=>  v1 . (v2 x u1) = s: fix the relative angle about u1 with an
    // angle coordinate held constant.
    const CoordId th = add_angle(label + ".angle", VecExpr::vector(v1), VecExpr::vector(v2), NAN,
                                 VecExpr::vector(u1), context_);
    add_driver(label + " (no rotation)", th, TimeFunction::constant_value(initial_value(th)));
  } else {
    add_dot(label + " (no rotation)", VecExpr::vector(v1), VecExpr::vector(v2), c);
  }
}

void ModelBuilder::add_universal(const std::string& label, PointId a, PointId b, VectorId u, VectorId v) {
  add_coincident(label + " (point)", a, b);
  add_perpendicular(label + " (cross)", VecExpr::vector(u), VecExpr::vector(v));
}

void ModelBuilder::add_driver(const std::string& label, CoordId c, const TimeFunction& f) {
  if (c.index < 0 || c.index >= static_cast<int>(coords_.size()))
    throw ModelError(label + ": driver of an unknown coordinate");
  auto k = std::make_unique<DriverConstraint>(c.index, f);
  k->set_dofs({c.index});
  add_constraint(std::move(k), label);
}

int ModelBuilder::add_input(const std::string& name, const std::string& unit, double min, double max) {
  if (find_input(name)) throw ModelError("input '" + name + "' is already declared");
  if (!(min <= max)) throw ModelError("input '" + name + "': the range [min, max] is empty");
  inputs_.push_back({name, unit, min, max});
  return static_cast<int>(inputs_.size()) - 1;
}

void ModelBuilder::add_force(std::unique_ptr<Force> force) { forces_.push_back(std::move(force)); }

// ---- outputs and initial conditions ----------------------------------------------------
void ModelBuilder::add_point_output(const std::string& name, const VecExpr& e, int derivative) {
  if (derivative < 0 || derivative > 2) throw ModelError("output '" + name + "': derivative must be 0, 1 or 2");
  ColumnMap cols;
  OutputInfo o;
  o.kind = OutputInfo::Kind::point;
  o.name = name;
  o.expr = globalize(compile(e, cols));
  o.derivative = derivative;
  outputs_.push_back(o);
}

void ModelBuilder::add_coordinate_output(const std::string& name, CoordId c, int derivative) {
  if (derivative < 0 || derivative > 2) throw ModelError("output '" + name + "': derivative must be 0, 1 or 2");
  OutputInfo o;
  o.kind = OutputInfo::Kind::coordinate;
  o.name = name;
  o.coord = c.index;
  o.derivative = derivative;
  outputs_.push_back(o);
}

void ModelBuilder::set_initial_position(CoordId c, double value, bool given) {
  q0_.at(static_cast<size_t>(c.index)) = value;
  if (given) given_positions_.push_back(c.index);
}

void ModelBuilder::set_initial_velocity(CoordId c, double value) {
  qd0_.at(static_cast<size_t>(c.index)) = value;
  given_velocities_.push_back(c.index);
}

void ModelBuilder::set_independent(const std::vector<CoordId>& z) {
  independent_.clear();
  for (auto c : z) independent_.push_back(c.index);
}

}  // namespace twin::mbs

// ---- build -----------------------------------------------------------------------------
namespace twin::mbs {

Model ModelBuilder::build() {
  Model m;
  m.name = name_;
  m.source = source_;
  m.dim = dim_;
  m.nq = static_cast<int>(coords_.size());
  m.coords = coords_;
  m.points = points_;
  m.vectors = vectors_;
  m.bodies = bodies_;
  m.inputs = inputs_;
  m.outputs = outputs_;
  m.mass = mass_;
  m.gravity = gravity_;
  // Gravity terms were accumulated with the gravity at the time of each body; recompute
  // from scratch so set_gravity may come after the bodies.
  m.gravity_force = Eigen::VectorXd::Zero(m.nq);
  for (const auto& [dofs, C] : first_moments_) {
    const Eigen::VectorXd q = C.transpose() * gravity_.head(dim_);
    for (size_t i = 0; i < dofs.size(); ++i) m.gravity_force[dofs[i]] += q[static_cast<Eigen::Index>(i)];
  }
  m.q0 = Eigen::Map<const Eigen::VectorXd>(q0_.data(), m.nq);
  m.qd0 = Eigen::Map<const Eigen::VectorXd>(qd0_.data(), m.nq);
  m.given_positions = given_positions_;
  m.given_velocities = given_velocities_;
  m.independent = independent_;
  m.solver = solver_;
  m.constraints = std::move(constraints_);
  m.constraint_where = constraint_where_;
  m.coord_where = coord_where_;
  m.forces = std::move(forces_);
  m.force_state_size = 0;
  for (auto& f : m.forces) {
    f->set_state_offset(m.force_state_size);
    m.force_state_size += f->state_size();
  }
  int row = 0;
  for (const auto& c : m.constraints) {
    m.constraint_row.push_back(row);
    row += c->rows();
  }
  m.nc = row;
  if (m.nq == 0) throw ModelError(m.where() + ": the model has no moving points or coordinates");
  return m;
}

}  // namespace twin::mbs
