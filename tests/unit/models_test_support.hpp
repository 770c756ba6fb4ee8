#pragma once
// Helpers of the vehicle-model tests: run a model file's model, read one force element's
// generalized force.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"

namespace twin::models::testing {

// Integrates from the model's initial state to t_end with its solver settings at step dt
// (an ADD_FAILURE and the state so far if a step does not converge).
inline mbs::Data run_model(const std::shared_ptr<const mbs::Model>& m, double dt, double t_end) {
  auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
  mbs::Data d(*m);
  integ->initialize(d);
  const long n = std::lround(t_end / dt);
  for (long i = 0; i < n; ++i) {
    const auto r = integ->step(d, dt);
    if (!r.converged) {
      ADD_FAILURE() << r.message;
      break;
    }
  }
  return d;
}

// Parked: runs 12 s at 1 ms and returns the state; x_settled gets O.x at 2 s, creep its
// change from 2 s to 12 s (RecordProperty'd both). A step that fails is a test failure.
inline mbs::Data parked_creep(const std::shared_ptr<const mbs::Model>& m, double& x_settled, double& creep) {
  auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
  mbs::Data d(*m);
  integ->initialize(d);
  const int x = m->coordinate_index("O.x");
  for (int i = 1; i <= 12000; ++i) {
    const auto r = integ->step(d, 1e-3);
    if (!r.converged) {
      ADD_FAILURE() << r.message;
      break;
    }
    if (i == 2000) x_settled = d.q[x];
  }
  creep = d.q[x] - x_settled;
  ::testing::Test::RecordProperty("creep_10s_m", std::to_string(creep));
  ::testing::Test::RecordProperty("settled_x_m", std::to_string(x_settled));
  return d;
}

// The generalized force of the force element `label` at state d, over its dofs.
inline std::vector<double> element_force(const mbs::Model& m, const mbs::Data& d, const std::string& label) {
  for (const auto& f : m.forces) {
    if (f->label() != label) continue;
    std::vector<double> Q(static_cast<std::size_t>(f->cols()), 0.0);
    mbs::EvalContext x;
    x.t = d.t;
    x.q = d.q.data();
    x.qd = d.qd.data();
    f->evaluate(x, Q.data(), nullptr, nullptr);
    return Q;
  }
  ADD_FAILURE() << "no force element " << label;
  return std::vector<double>(16, 0.0);
}

}  // namespace twin::models::testing
