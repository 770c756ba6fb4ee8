#include "twin/mbs/rotor.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross

namespace twin::mbs {

namespace {

using V3 = Eigen::Vector3d;

class RotorCoupling final : public Force {
 public:
  explicit RotorCoupling(double is) : is_(is) {}
  bool inertial() const override { return true; }
  bool has_tangents() const override { return false; }

  void evaluate(const EvalContext& x, double* Q, double* /*K*/, double* /*C*/) const override {
    const Frame f = frame(x);
    const V3 kdd = x.qdd ? vec(x.qdd, 3) : V3::Zero();
    const double thdd = x.qdd ? x.qdd[dofs_[6]] : 0.0;
    const V3 ad_k = f.ad.cross(f.k);
    const V3 qa = is_ * f.thd * f.k.cross(f.kd);
    const V3 qk = -is_ * (thdd * f.n + f.thd * ad_k + 2.0 * f.thd * f.a.cross(f.kd));
    for (int i = 0; i < 3; ++i) {
      Q[i] += qa[i];
      Q[3 + i] += qk[i];
    }
    Q[6] += -is_ * (f.n.dot(kdd) + ad_k.dot(f.kd));
  }

  void inertia(const EvalContext& x, double* M) const override {
    const V3 n = vec(x.q, 0).cross(vec(x.q, 3));
    for (int i = 0; i < 3; ++i) {
      M[(3 + i) * 7 + 6] += is_ * n[i];
      M[6 * 7 + 3 + i] += is_ * n[i];
    }
  }

  double kinetic_energy(const EvalContext& x) const override {
    const Frame f = frame(x);
    return is_ * f.thd * f.n.dot(f.kd);
  }

 private:
  struct Frame {
    V3 a, k, n, ad, kd;
    double thd;
  };
  V3 vec(const double* v, int k) const { return V3(v[dofs_[k]], v[dofs_[k + 1]], v[dofs_[k + 2]]); }
  Frame frame(const EvalContext& x) const {
    Frame f;
    f.a = vec(x.q, 0);
    f.k = vec(x.q, 3);
    f.n = f.a.cross(f.k);
    f.ad = vec(x.qd, 0);
    f.kd = vec(x.qd, 3);
    f.thd = x.qd[dofs_[6]];
    return f;
  }
  double is_;
};

}  // namespace

std::unique_ptr<Force> make_rotor_coupling(double spin_inertia) { return std::make_unique<RotorCoupling>(spin_inertia); }

}  // namespace twin::mbs
