#include "twin/models/drivetrain.hpp"

#include <cmath>
#include <set>

namespace twin::models {
namespace {

class SpeedControl final : public mbs::Force {
 public:
  SpeedControl(mbs::TimeFunction rate, double gain) : rate_(std::move(rate)), gain_(gain) {}
  void evaluate(const mbs::EvalContext& x, double* Q, double* /*K*/, double* C) const override {
    const int n = cols();
    double mean = 0.0;
    for (int i = 0; i < n; ++i) mean += x.qd[dofs_[static_cast<std::size_t>(i)]];
    mean /= n;
    const double cmd = rate_(x.t, x.input_value, x.input_rate, x.input_accel).value;
    const double tau = -gain_ * (mean - cmd);
    for (int i = 0; i < n; ++i) Q[i] += tau;
    if (C)
      for (int i = 0; i < n * n; ++i) C[i] += gain_ / n;  // -d tau_i / d qd_j
  }
  double dissipated_power(const mbs::EvalContext&) const override { return 0.0; }  // a motor: not a damper

 private:
  mbs::TimeFunction rate_;
  double gain_;
};

}  // namespace

std::vector<int> coordinate_dofs(const std::vector<mbs::CoordId>& coords, const std::string& what) {
  if (coords.empty()) throw mbs::ModelError(what + ": no coordinates");
  std::set<int> seen;
  std::vector<int> dofs;
  for (const auto& c : coords) {
    if (!seen.insert(c.index).second) throw mbs::ModelError(what + ": a coordinate is listed twice");
    dofs.push_back(c.index);
  }
  return dofs;
}

void add_speed_control(mbs::ModelBuilder& b, const std::string& label, const std::vector<mbs::CoordId>& coords,
                       const mbs::TimeFunction& rate, double gain) {
  const std::string what = "speed control '" + label + "'";
  std::vector<int> dofs = coordinate_dofs(coords, what);
  if (!(gain > 0.0) || !std::isfinite(gain)) throw mbs::ModelError(what + ": gain must be positive (N m s/rad)");
  auto f = std::make_unique<SpeedControl>(rate, gain);
  f->set_dofs(std::move(dofs));
  f->set_label(label);
  b.add_force(std::move(f));
}

}  // namespace twin::models
