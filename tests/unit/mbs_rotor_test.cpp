// The rotor (ModelBuilder::add_rotor, twin/mbs/rotor.hpp) against the same wheel built as
// a body with rim vectors, whose constant natural-coordinate mass matrix holds every
// gyroscopic term exactly: a heavy symmetric top, a spinning wheel on an axle frame
// pivoting about a fixed point. Both are trapezoidal discretizations of one ODE, so they
// must agree to O(dt^2), and the rotor model must conserve energy as the other does.
#include <gtest/gtest.h>

#include <cmath>

#include "twin/mbs/data.hpp"
#include "twin/mbs/integrator.hpp"
#include "twin/mbs/model_builder.hpp"

namespace twin::mbs {
namespace {

constexpr double kL = 0.3;         // pivot to wheel centre, m
constexpr double kWheelMass = 2.0;  // kg
constexpr double kIs = 0.02, kIt = 0.011;  // kg m^2 about the wheel's cog
constexpr double kFrameMass = 0.5;
constexpr double kSpin = 100.0;  // rad/s: far from a fast top (nutation ~0.9 rad), the coupling at full strength

std::shared_ptr<const Model> top(bool rotor, double spin) {
  ModelBuilder b(rotor ? "top_rotor" : "top_rim", 3);
  b.set_gravity({0, 0, -9.81});
  const PointId O = b.add_point("O", {0, 0, 0}, true);
  const PointId P = b.add_point("P", {0, 0, 0});  // the frame's pivot point
  const PointId C = b.add_point("C", {kL, 0, 0});
  const VectorId a = b.add_vector("a", {1, 0, 0});  // the spin axis, along the arm
  const VectorId k = b.add_vector("k", {0, 0, 1});
  const VectorId w = b.add_vector("w", {0, 1, 0});
  b.add_spatial_body("frame", {C, P}, {k, w, a}, kFrameMass, {kL, 0, 0},
                     Mat3(Vec3(1e-3, 1e-3, 1e-3).asDiagonal()));
  b.add_coincident("pivot", P, O);
  const Mat3 Iw = Vec3(kIs, kIt, kIt).asDiagonal();
  CoordId th;
  if (rotor) {
    th = b.add_rotor("wheel", *b.find_body("frame"), a, k, kWheelMass, {kL, 0, 0}, Iw, "theta");
  } else {
    const VectorId e = b.add_vector("e", {0, 0, 1});
    const VectorId f = b.add_vector("f", {0, 1, 0});
    b.add_spatial_body("wheel", {C}, {a, e, f}, kWheelMass, {kL, 0, 0}, Iw);
    th = b.add_angle("theta", VecExpr::vector(k), VecExpr::vector(e), 0.0, VecExpr::vector(a));
    // The wheel spins about a: e' = omega a x e, f' = omega a x f.
    for (int i = 0; i < 3; ++i) {
      b.set_initial_velocity(b.vector_coord(e, i), spin * Vec3(0, -1, 0)[i]);
      b.set_initial_velocity(b.vector_coord(f, i), spin * Vec3(0, 0, 1)[i]);
    }
  }
  // The frame starts at rest (given, or the velocity problem would share the spin
  // between the wheel and the frame by their inertia about the axis).
  for (int i = 0; i < 3; ++i) {
    b.set_initial_velocity(b.vector_coord(k, i), 0.0);
    b.set_initial_velocity(b.vector_coord(w, i), 0.0);
  }
  b.set_initial_velocity(th, spin);
  b.add_point_output("C", VecExpr::point(C));
  return std::make_shared<const Model>(b.build());
}

struct TopRun {
  Vec3 c;             // wheel centre at the end
  double theta_rate;  // relative spin at the end
  double energy_drift;  // max |E - E0| / E0
};

TopRun simulate(bool rotor, double dt, double t_end, double spin = kSpin) {
  const auto m = top(rotor, spin);
  IntegratorOptions o;
  o.tolerance = 1e-12;
  auto integ = make_integrator(m, o);
  Data d(*m);
  integ->initialize(d);
  const double e0 = kinetic_energy(*m, d) + potential_energy(*m, d);
  double drift = 0.0;
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int i = 0; i < n; ++i) {
    const StepReport r = integ->step(d, dt);
    EXPECT_TRUE(r.converged) << r.message;
    if (!r.converged) break;
    drift = std::max(drift, std::abs(kinetic_energy(*m, d) + potential_energy(*m, d) - e0) / std::abs(e0));
  }
  const int cx = m->coordinate_index("C.x");
  return {Vec3(d.q[cx], d.q[cx + 1], d.q[cx + 2]), d.qd[m->coordinate_index("theta")], drift};
}

TEST(Rotor, HeavyTopAgreesWithTheRimVectorWheelToSecondOrder) {
  const double t_end = 1.0;
  const TopRun r1 = simulate(true, 1e-3, t_end), s1 = simulate(false, 1e-3, t_end);
  const TopRun r2 = simulate(true, 2.5e-4, t_end), s2 = simulate(false, 2.5e-4, t_end);
  const double gap1 = (r1.c - s1.c).norm(), gap2 = (r2.c - s2.c).norm();
  // The top precesses by half a turn and nods by 0.07 m: C moves 0.6 m.
  EXPECT_GT((r2.c - Vec3(kL, 0, 0)).norm(), 0.5);
  // Second order: a quarter of the step, a sixteenth of the gap (measured: 9.3e-4 m at
  // 1 ms, 5.8e-5 m at 0.25 ms). The gap is the rim-vector model's error: its rim turns
  // 0.1 rad per millisecond, while the rotor's end point moves by 5e-6 m between the two
  // steps.
  EXPECT_LT(gap2, 2e-4) << "gap at dt = 1 ms " << gap1;
  EXPECT_GT(gap1 / std::max(gap2, 1e-15), 8.0) << gap1 << " " << gap2;
  EXPECT_LT((r1.c - r2.c).norm(), 2e-5);
  EXPECT_NEAR(r2.theta_rate, s2.theta_rate, 1e-4 * kSpin);
  // Energy: 2.6e-8 of it (the rim-vector model: 3e-6).
  EXPECT_LT(r2.energy_drift, 1e-6);
  EXPECT_LT(r1.energy_drift, 1e-5);
}

TEST(Rotor, HeavyTopPrecessesAtTheGyroscopicRate) {
  // Released with its frame at rest, a fast top falls into a cuspidal nutation whose mean
  // precession rate is M g l / (Is omega) to first order in M g l I1 / (Is omega)^2, I1
  // its transverse inertia about the pivot (Goldstein, Classical Mechanics, sec. 5.7): at
  // 1000 rad/s that ratio is 0.004 and the rate 0.368 rad/s, and the axis dips by
  // 2 M g l I1 / (Is omega)^2 = 8.7 mrad at most (2.6 mm at C).
  const double spin = 1000.0, dt = 5e-4, t_end = 2.0;
  const TopRun r = simulate(true, dt, t_end, spin);
  const double mgl = (kWheelMass + kFrameMass) * 9.81 * kL;
  const double expected = mgl / (kIs * spin);
  const double azimuth = std::atan2(r.c.y(), r.c.x());
  EXPECT_NEAR(azimuth / t_end, expected, 0.01 * expected);
  EXPECT_LT(-r.c.z(), 0.0027);
  EXPECT_GT(-r.c.z(), -1e-6);
}

TEST(Rotor, BadRotorsAreRefused) {
  ModelBuilder b("bad", 3);
  const PointId C = b.add_point("C", {0, 0, 0});
  const VectorId a = b.add_vector("a", {1, 0, 0});
  const VectorId k = b.add_vector("k", {0, 0, 1});
  const VectorId tilted = b.add_vector("t", {0.1, 0, 1});
  const VectorId w = b.add_vector("w", {0, 1, 0});
  const int body = b.add_spatial_body("frame", {C}, {a, k, w, tilted}, 1.0, {0, 0, 0}, Mat3::Identity());
  const Mat3 ok = Vec3(0.02, 0.01, 0.01).asDiagonal();
  EXPECT_THROW(b.add_rotor("r1", body, a, tilted, 1.0, {0, 0, 0}, ok, "th1"), ModelError);
  EXPECT_THROW(b.add_rotor("r2", body, a, k, 1.0, {0, 0, 0}, Mat3(Vec3(0.02, 0.01, 0.015).asDiagonal()), "th2"),
               ModelError);
  EXPECT_THROW(b.add_rotor("r3", body, a, k, 1.0, {0, 0, 0}, Mat3::Zero(), "th3"), ModelError);
  EXPECT_NO_THROW(b.add_rotor("r4", body, a, k, 1.0, {0, 0, 0}, ok, "th4"));
}

}  // namespace
}  // namespace twin::mbs
