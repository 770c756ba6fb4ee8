// External loads: a force at a material point and a torque on a body, each from model
// inputs and/or a constant.
#include <Eigen/Geometry>
#include <cmath>
#include <memory>

#include "twin/mbs/forces.hpp"

namespace twin::mbs {

namespace {

// constant + the inputs that are given (index -1 or no input array: zero).
Vec3 load_vector(const EvalContext& x, const std::array<int, 3>& inputs, const Vec3& constant) {
  Vec3 v = constant;
  if (x.input_value)
    for (int k = 0; k < 3; ++k)
      if (inputs[k] >= 0) v[k] += x.input_value[inputs[k]];
  return v;
}

void check_inputs(const std::string& what, const std::array<int, 3>& inputs, const Vec3& c) {
  for (int k = 0; k < 3; ++k)
    if (inputs[k] < -1) throw ModelError(what + ": input index must be >= -1");
  if (!c.allFinite()) throw ModelError(what + ": constant must be finite");
}

// Q = J^T F with F independent of q and qd: no tangents. External work, no stored energy.
class PointLoad final : public Force {
 public:
  PointLoad(LocalExpr point, const std::array<int, 3>& inputs, const Vec3& constant)
      : point_(std::move(point)), inputs_(inputs), constant_(constant) {}
  void evaluate(const EvalContext& x, double* Q, double*, double*) const override {
    add_jt(point_, load_vector(x, inputs_, constant_), Q);
  }

 private:
  LocalExpr point_;
  std::array<int, 3> inputs_;
  Vec3 constant_;
};

// Planar: the body angle is theta = atan2(d_y, d_x) + const for a body-fixed segment d
// (here the material image of the world unit x), so the virtual work tau dtheta gives
//   Q = tau J^T grad(theta),  grad(theta) = (-d_y, d_x) / |d|^2,
//   K = -tau J^T H J,  H = [[2 dx dy, dy^2 - dx^2], [dy^2 - dx^2, -2 dx dy]] / |d|^4.
// This is exact off the constraint manifold too (for a constant tau it is the gradient of
// -tau theta), and for a bar equals the couple +-tau R90 (pj - pi) / L^2.
// Spatial: e_k, the material images of the world unit axes, are orthonormal on the
// manifold, and a rotation dphi moves them by de_k = dphi x e_k, so
// dphi = 1/2 sum_k e_k x de_k; the virtual work tau . dphi = 1/2 sum_k (tau x e_k) . de_k
// gives Q = 1/2 sum_k J_k^T (tau x e_k), linear in q: K = -1/2 sum_k J_k^T [tau]x J_k.
class BodyTorque final : public Force {
 public:
  BodyTorque(std::array<LocalExpr, 3> e, int n, const std::array<int, 3>& inputs,
             const Vec3& constant)
      : e_(std::move(e)), n_(n), inputs_(inputs), constant_(constant) {}

  void evaluate(const EvalContext& x, double* Q, double* K, double*) const override {
    const Vec3 tau = load_vector(x, inputs_, constant_);
    if (n_ == 1) {
      const Vec3 d = e_[0].value(x.q);
      const double r2 = d.x() * d.x() + d.y() * d.y();
      if (!(r2 > 0.0)) return;
      const double t = tau.z();
      add_jt(e_[0], (t / r2) * Vec3(-d.y(), d.x(), 0.0), Q);
      if (K) {
        Mat3 H = Mat3::Zero();
        H(0, 0) = 2.0 * d.x() * d.y();
        H(1, 1) = -H(0, 0);
        H(0, 1) = H(1, 0) = d.y() * d.y() - d.x() * d.x();
        add_jt_a_j(e_[0], (-t / (r2 * r2)) * H, cols(), K);
      }
      return;
    }
    Mat3 S;  // [tau]x
    S << 0.0, -tau.z(), tau.y(), tau.z(), 0.0, -tau.x(), -tau.y(), tau.x(), 0.0;
    for (int k = 0; k < 3; ++k) {
      add_jt(e_[k], 0.5 * tau.cross(e_[k].value(x.q)), Q);
      if (K) add_jt_a_j(e_[k], -0.5 * S, cols(), K);
    }
  }

 private:
  std::array<LocalExpr, 3> e_;
  int n_;  // 1: planar (e_[0] only), 3: spatial
  std::array<int, 3> inputs_;
  Vec3 constant_;
};

}  // namespace

void add_point_load(ModelBuilder& b, const std::string& label, const VecExpr& point,
                    const std::array<int, 3>& inputs, const Vec3& constant) {
  check_inputs("point load '" + label + "'", inputs, constant);
  ColumnMap cols;
  LocalExpr e = b.compile(point, cols);
  auto f = std::make_unique<PointLoad>(std::move(e), inputs, constant);
  f->set_dofs(cols.dofs());
  f->set_label(label);
  b.add_force(std::move(f));
}

void add_body_torque(ModelBuilder& b, const std::string& label, int body,
                     const std::array<int, 3>& inputs, const Vec3& constant) {
  check_inputs("body torque '" + label + "'", inputs, constant);
  const int n = b.dim() == 2 ? 1 : 3;
  // Body-fixed unit segments: material images of world unit axes (constants cancel).
  const VecExpr origin = b.body_point(body, Vec3::Zero());
  ColumnMap cols;
  std::array<LocalExpr, 3> e;
  for (int k = 0; k < n; ++k) {
    e[k] = b.compile(VecExpr::diff(b.body_point(body, Vec3::Unit(k)), origin), cols);
  }
  auto f = std::make_unique<BodyTorque>(std::move(e), n, inputs, constant);
  f->set_dofs(cols.dofs());
  f->set_label(label);
  b.add_force(std::move(f));
}

}  // namespace twin::mbs
